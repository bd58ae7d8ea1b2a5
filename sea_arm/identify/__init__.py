"""Identification of an SEA from a bench recording (``sea-arm identify``)."""
