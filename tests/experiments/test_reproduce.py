"""`mrafsc reproduce --quick` end to end: every case runs shortened, figures, claims schema, report."""

import json
import re

import numpy as np
import pytest

from mrafsc.cli import main
from mrafsc.experiments.claims import VERDICTS
from mrafsc.experiments.figures import FIGURES


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("reproduce")
    assert main(["reproduce", "--quick", "--no-progress", "--out", str(d)]) == 0
    return d


def test_every_case_and_variant_ran(out):
    summary = json.loads((out / "summary.json").read_text())
    expected = {
        "case1": {"with_layer", "without_layer"},  # the relay is the reading "relay", not a headline run
        "case2": {"emod_projection", "no_emod_projection", "emod_no_projection", "no_emod_no_projection"},
        "case3a": {"mimo", "siso"},
        "case3b": {"mimo_payload", "mimo_no_payload", "siso_payload", "siso_no_payload"},
    }
    for case, variants in expected.items():
        assert set(summary["metrics"][case]) == variants
        for v in variants:
            m = json.loads((out / case / v / "metrics.json").read_text())
            if v == "no_emod_no_projection":  # the one variant allowed to run away
                assert "diverged" in m or len(m["rms_error_deg"]) == 3
            else:
                assert "diverged" not in m and len(m["rms_error_deg"]) == 3
    assert {r["controller"] for r in summary["baselines"]} == {
        "pd",
        "computed_torque",
        "computed_torque_rigid_body",
        "smc",
        "computed_torque_payload_unknown",
    }
    # every MRAFSC run of the headline ran on the compiled engine
    for case in expected:
        for v in expected[case]:
            m = json.loads((out / case / v / "metrics.json").read_text())
            if "diverged" not in m:
                assert m["engine"] == "compiled", (case, v)


def test_every_reading_ran_and_recorded_its_runs(out):
    from mrafsc.experiments.readings import READINGS

    summary = json.loads((out / "summary.json").read_text())
    assert [r["name"] for r in summary["readings"]] == [r.name for r in READINGS]
    assert set(summary["laws"]) == {"sign_fix", "saturated", "gradient", "deadzone"}
    for t in summary["laws"].values():
        assert t["multiplier"] in [h[0] for h in t["history"]] and t["protocol"]
    assert summary["speeds"]["case1"]["ratio"] <= 1.0
    assert summary["speeds"]["case1"]["time_scale"] >= 0.43
    # a plant reading's runs are saved under readings/<name>
    m = json.loads((out / "readings" / "friction_off" / "case1" / "with_layer" / "metrics.json").read_text())
    head = json.loads((out / "case1" / "with_layer" / "metrics.json").read_text())
    assert m["rms_error_deg"] != head["rms_error_deg"]


def test_claims_follow_the_schema(out):
    claims = json.loads((out / "claims.json").read_text())
    ids = {c["id"] for c in claims}
    for needed in (
        "boundary_layer_chattering",
        "boundary_layer_cost",
        "emod_bounded",
        "mimo_speed_doubling",
        "mimo_payload_vs_siso",
        "mimo_payload_holds",
        "erratum_P11_range",
        "erratum_eq27_sign",
    ):
        assert needed in ids
    for c in claims:
        assert set(c) >= {
            "id",
            "claim",
            "metric",
            "values",
            "threshold",
            "verdict",
            "detail",
            "kind",
            "readings",
            "robust",
            "headline_reading",
            "causes",
        }
        assert c["kind"] in ("claim", "erratum")
        words = VERDICTS if c["kind"] == "claim" else ("confirmed", "not confirmed")
        assert c["verdict"] in words
        assert isinstance(c["values"], dict) and c["threshold"]
        assert c["headline_reading"] == "headline"
        assert c["readings"][0]["reading"] == "headline" and c["readings"][0]["values"] == c["values"]
        assert all(r["verdict"] in words and isinstance(r["values"], dict) for r in c["readings"])
        assert c["robust"] == (len({r["verdict"] for r in c["readings"]}) == 1)
        if c["kind"] == "claim" and c["verdict"] != "reproduced":
            assert c["causes"], c["id"]  # every claim not (or partly) reproduced says why
    kinds = {c["id"]: c["kind"] for c in claims}
    assert kinds["erratum_P11_range"] == kinds["erratum_eq27_sign"] == "erratum"
    assert kinds["fig5_accuracy"] == "claim"
    by_id = {c["id"]: c for c in claims}
    assert len(by_id["boundary_layer_chattering"]["readings"]) >= 8
    assert "gradient" not in {r["reading"] for r in by_id["boundary_layer_chattering"]["readings"]}


def test_every_figure_is_written_with_labelled_axes(out):
    for name in FIGURES:
        png, svg = out / f"{name}.png", out / f"{name}.svg"
        assert png.stat().st_size > 10_000
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        text = svg.read_text()
        assert "time (s)" in text
        assert re.search(r"\((deg|V|mm|-)\)", text), name  # a unit on the y axis
        assert "Fig." in text


def test_report_embeds_figures_and_lists_claims(out):
    md = (out / "report.md").read_text()
    for section in (
        "## Claims",
        "## Errata",
        "## Verdict matrix",
        "## Readings",
        "## Reinterpretations",
        "## Baselines",
        "deviations.md",
        "Tuning protocol",
    ):
        assert section in md, section
    assert "fig05.png" in md
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == len(FIGURES)
    claims = json.loads((out / "claims.json").read_text())
    for c in claims:
        assert c["id"] in md
    # every figure's caption states the speed scale
    for name in FIGURES:
        line = next(x for x in md.splitlines() if x.startswith(f"*{name}*:"))
        assert "of the printed speed" in line, name


class _Tables:
    """Cells per row of every <table> of an HTML page."""

    def __init__(self, text):
        from html.parser import HTMLParser

        self.tables = []
        outer = self

        class P(HTMLParser):
            def handle_starttag(self, tag, attrs):
                if tag == "table":
                    outer.tables.append([])
                elif tag == "tr":
                    outer.tables[-1].append(0)
                elif tag in ("td", "th"):
                    outer.tables[-1][-1] += 1

        P().feed(text)


def test_every_html_table_row_has_as_many_cells_as_its_header(out):
    t = _Tables((out / "report.html").read_text())
    assert len(t.tables) >= 6
    for rows in t.tables:
        assert rows and all(n == rows[0] for n in rows), rows
    # the verdict matrix: claim + one column per reading + robust, one row per claim
    from mrafsc.experiments.readings import READINGS

    claims = json.loads((out / "claims.json").read_text())
    assert [len(READINGS) + 2] * (len(claims) + 1) in t.tables


def test_markdown_claims_table_rows_match_their_header(out):
    from mrafsc.experiments.claims import markdown_table
    from mrafsc.experiments.report import _split_row

    for text in ((out / "report.md").read_text(), markdown_table(out / "claims.json")):
        block: list[int] = []
        for line in text.splitlines() + [""]:
            if line.startswith("|"):
                block.append(len(_split_row(line)))
            elif block:
                assert all(n == block[0] for n in block), block
                block = []


def test_report_html_renders_in_a_headless_browser(out, tmp_path):
    import shutil
    import subprocess

    exe = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    if exe is None:
        pytest.skip("no chromium on this machine")
    png = tmp_path / "report.png"
    cmd = [
        exe,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
        f"--screenshot={png}",
        "--window-size=1400,4000",
        (out / "report.html").as_uri(),
    ]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    from PIL import Image

    img = Image.open(png).convert("L")
    assert img.size == (1400, 4000)
    # a page with text, tables and figures, not a blank or an error page: many distinct grey levels
    # and a good share of non-white pixels
    hist = img.histogram()
    assert sum(1 for h in hist if h > 0) > 50
    assert 1.0 - hist[255] / (1400 * 4000) > 0.05


def test_case3a_tuning_is_recorded(out):
    t = json.loads((out / "summary.json").read_text())["tuning_case3a"]
    assert t["tuned"] in ("siso", "mimo")
    assert len(t["siso_history"]) >= 3
    assert np.isfinite(t["siso_error"]) and np.isfinite(t["mimo_error"])
    assert t["mismatch"] == pytest.approx(abs(t["siso_error"] - t["mimo_error"]) / t["mimo_error"])
    claims = {c["id"]: c for c in json.loads((out / "claims.json").read_text())}
    if t["mismatch"] > 0.05:  # quick mode's short search may not match: the claim must say so
        assert claims["mimo_speed_doubling"]["verdict"] == "not reproduced"
        assert "tuning failed" in claims["mimo_speed_doubling"]["detail"]
