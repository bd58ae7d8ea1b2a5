"""``sea-arm safety-case``: an ISO 13482-style safety case of a robot (:mod:`.case`), above the
campaigns it runs."""
