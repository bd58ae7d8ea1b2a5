"""`sea-arm safety-case`: one document per robot, every number from the JSON beside it."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser

import pytest

from sea_arm.cli import main

NUMBER = re.compile(r"[+-]?\d+(?:\.\d+)?(?:e[+-]?\d+)?")


class _Text(HTMLParser):
    """The page's text outside commands (<code>) and figures."""

    def __init__(self):
        super().__init__()
        self.skip, self.text = 0, []

    def handle_starttag(self, tag, attrs):
        self.skip += tag in ("code", "style", "title")

    def handle_endtag(self, tag):
        self.skip -= tag in ("code", "style", "title")

    def handle_data(self, data):
        if not self.skip:
            self.text.append(data)


def _json_numbers(value, found: list, words: set) -> None:
    if isinstance(value, bool):
        return
    if isinstance(value, (int, float)):
        found.append(float(value))
    elif isinstance(value, str):
        words.update(NUMBER.findall(value))
        words.update(NUMBER.findall(value.replace("_", " ")))
    elif isinstance(value, dict):
        for k, v in value.items():
            _json_numbers(k, found, words)
            _json_numbers(v, found, words)
    elif isinstance(value, list):
        for v in value:
            _json_numbers(v, found, words)


@pytest.mark.slow  # five scenario runs, four folds, the validation and Chromium (~20 s)
@pytest.mark.skipif(not __import__("shutil").which("chromium"), reason="needs chromium")
def test_the_case_has_every_hazard_the_fold_the_pressures_and_only_json_numbers(tmp_path, capsys):
    out = tmp_path / "case"
    code = main(["safety-case", "arm", "--scenarios", "handshake", "wave-bump", "--samples", "0",
                 "--out", str(out), "--quiet"])  # fmt: skip
    case = json.loads((out / "safety_case.json").read_text())
    assert code == (0 if case["verdict"] == "PASS" else 1)
    assert (out / "safety_case.pdf").read_bytes()[:5] == b"%PDF-"
    assert [h["id"] for h in case["hazards"]] == ["H1", "H2", "H3", "H4", "H5"]
    assert all(h["verdict"] in ("PASS", "FAIL", "NOT SHOWN") for h in case["hazards"])
    fold = case["evidence"]["clamping"]["elbow_fold"]["metrics"]["clamp"]
    assert fold["peak_force_n"] > 0 and len(fold["pressure_by_area"]) == 3  # the forearm's areas
    impacts = case["evidence"]["scenarios"]["wave-bump"]["metrics"]["pfl"]["impact_pressure"]
    assert {c["area"] for c in impacts["hand"]} >= {"palm_d", "forefinger_pad_d"}
    printed = capsys.readouterr().out
    for hazard in case["hazards"]:
        assert f"{hazard['id']} {hazard['verdict']}" in printed
    # every number on the page is one of the JSON's, at the precision printed
    page = _Text()
    page.feed((out / "safety_case.html").read_text())
    values, words = [], set()
    _json_numbers(case, values, words)
    for token in NUMBER.findall(" ".join(page.text)):
        if token in words or token.lstrip("+-") in words:
            continue
        wanted = float(token)
        if "e" in token:  # a 3-significant-digit figure
            assert any(abs(v - wanted) <= 5e-3 * abs(wanted) for v in values), token
            continue
        decimals = len(token.split(".")[1]) if "." in token else 0
        assert any(abs(round(v * scale, decimals) - wanted) < 1e-9 or
                   abs(round(abs(v) * scale, decimals) - abs(wanted)) < 1e-9
                   for v in values for scale in (1.0, 100.0, 1000.0)), token  # fmt: skip
