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
        "case1": {"with_layer", "without_layer"},  # the Phi -> 0 limit is the reading "without_limit"
        "case2": {"emod", "no_emod"},
        "case3a": {"mimo", "siso"},
        "case3b": {"mimo_payload", "mimo_no_payload", "siso_payload", "siso_no_payload"},
    }
    for case, variants in expected.items():
        assert set(summary["metrics"][case]) == variants
        for v in variants:
            m = json.loads((out / case / v / "metrics.json").read_text())
            assert "diverged" not in m and len(m["rms_error_deg"]) == 3
            assert m["engine"] == "compiled", (case, v)  # every MRAFSC run of the headline
            assert m["params"]["law"] == ("gradient" if v == "without_layer" else "sign_fix")
            assert len(m["startup_max_error_deg"]) == 3 and len(m["command_peak_ratio"]) == 3
    names = {r["controller"] for r in summary["baselines"]}
    assert names == {"pd", "computed_torque", "smc", "computed_torque_oracle", "smc_oracle"}  # case 1 in quick
    assert [c["case"] for c in summary["comparison"]] == ["case1"]


def test_the_headline_is_mrafsc_run_case1_and_the_case_files(out):
    checks = json.loads((out / "summary.json").read_text())["checks"]
    assert checks["run_case1"]["equal"] is True
    assert all(v["matches"] for v in checks["case_files"].values())
    md = (out / "report.md").read_text()
    assert "**identical** (every digit)" in md


def test_every_reading_and_perturbation_ran(out):
    from mrafsc.experiments.perturbations import perturbations
    from mrafsc.experiments.readings import all_readings, law_keys

    summary = json.loads((out / "summary.json").read_text())
    readings = all_readings(quick=True)
    assert [r["name"] for r in summary["readings"]] == [r.name for r in readings]
    assert summary["n_pairs"] > 0
    assert summary["perturbations"] == [p.name for p in perturbations(quick=True)]
    assert set(summary["laws"]) == {f"{law}/Phi={phi:g}" for law, phi in law_keys(readings)}
    for t in [*summary["laws"].values(), *summary["baseline_tuning"].values()]:
        assert (
            t["multiplier"] in [h[0] for h in t["history"]] and t["protocol"] == summary["headline_rates"]["protocol"]
        )
        assert t["budget"] == 3  # one budget for every controller
    assert summary["speeds"]["case1"]["ratio"] <= 1.0
    assert summary["speeds"]["case1"]["time_scale"] >= 0.43
    # a reading's runs are saved as one file
    m = json.loads((out / "readings" / "friction_off.json").read_text())
    head = json.loads((out / "case1" / "with_layer" / "metrics.json").read_text())
    assert m["case1"]["with_layer"]["rms_error_deg"] != head["rms_error_deg"]


def test_claims_follow_the_schema(out):
    claims = json.loads((out / "claims.json").read_text())
    ids = {c["id"] for c in claims}
    assert ids == {
        "boundary_layer_chattering",
        "boundary_layer_cost",
        "emod_bounded",
        "emod_tracking",
        "mimo_speed_doubling",
        "mimo_payload_vs_siso",
        "mimo_payload_holds",
        "fig5_accuracy",
        "guaranteed_bound",
        "erratum_P11_range",
        "erratum_eq27_sign",
    }
    for c in claims:
        assert set(c) >= {
            "id", "claim", "metric", "values", "threshold", "parts", "verdict", "detail", "kind", "readings",
            "flips", "robust", "headline_reading", "causes", "margin", "spread", "threshold_source",
        }  # fmt: skip
        assert c["kind"] in ("claim", "erratum")
        words = VERDICTS if c["kind"] == "claim" else ("confirmed", "not confirmed")
        assert c["verdict"] in words
        assert isinstance(c["values"], dict) and c["threshold"] and c["parts"] and c["threshold_source"]
        assert c["headline_reading"] == "headline"
        assert c["readings"][0]["reading"] == "headline" and c["readings"][0]["values"] == c["values"]
        assert all(r["verdict"] in words and isinstance(r["values"], dict) for r in c["readings"])
        # flips are exactly the readings whose verdict differs from the headline's
        assert [f["reading"] for f in c["flips"]] == [
            r["reading"] for r in c["readings"] if r["verdict"] != c["verdict"]
        ]
        assert c["robust"] == (not c["flips"])
        assert {"direction", "key", "value", "threshold", "relative", "flips_to"} <= set(c["margin"])
        assert {"n", "verdicts", "within", "samples", "set"} <= set(c["spread"])
        if c["id"] == "erratum_P11_range":
            assert c["spread"]["n"] == 0  # algebra: no runs
        else:
            assert c["spread"]["n"] == 3 and sum(c["spread"]["verdicts"].values()) == 3
        if c["kind"] == "claim" and c["verdict"] != "reproduced":
            assert c["causes"], c["id"]  # every claim not (or partly) reproduced says why
    by_id = {c["id"]: c for c in claims}
    assert "gradient" not in {r["reading"] for r in by_id["boundary_layer_chattering"]["readings"]}
    assert "projection_on" not in {r["reading"] for r in by_id["emod_bounded"]["readings"]}
    # the bound reads Phi, S and beta from the run it scores
    b = by_id["guaranteed_bound"]
    assert b["values"]["Phi"] == 0.1 and b["values"]["scale"] == 0.3 and b["values"]["beta"] == 10.0
    phi3 = next(r for r in b["readings"] if r["reading"] == "phi_0.3")
    assert phi3["values"]["Phi"] == 0.3
    assert by_id["fig5_accuracy"]["values"]["startup_max_error_deg"] > by_id["fig5_accuracy"]["values"]["max_error_deg"]


def test_every_figure_is_written_with_labelled_axes(out):
    for name in (*FIGURES, "phi_sweep"):
        png, svg = out / f"{name}.png", out / f"{name}.svg"
        assert png.stat().st_size > 10_000
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        text = svg.read_text()
        assert "time (s)" in text or name == "phi_sweep"
        assert re.search(r"\((deg|V|mm|-|V/s)\)", text), name  # a unit on the y axis
        assert "Fig." in text or name == "phi_sweep"


def test_report_embeds_figures_and_lists_claims(out):
    md = (out / "report.md").read_text()
    for section in (
        "## Claims",
        "## Errata",
        "## Verdict matrix",
        "## Spread over the perturbations",
        "## Tuning: one protocol",
        "## Baselines against the MRAFSC",
        "## Boundary-layer sweep",
        "## Reinterpretations",
        "### Readings that flip a verdict",
    ):
        assert section in md, section
    assert "fig05.png" in md and "phi_sweep.png" in md
    # the deviations are linked relatively, to a copy beside the report
    assert "[deviations.md](deviations.md)" in md and "file://" not in md
    assert (out / "deviations.md").read_text().startswith("# Deviations from the paper")
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == len(FIGURES) + 1  # and the Phi sweep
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
    assert len(t.tables) >= 8
    for rows in t.tables:
        assert rows and all(n == rows[0] for n in rows), rows
    # the verdict matrix: reading + one column per claim, one row per reading
    claims = json.loads((out / "claims.json").read_text())
    n_read = len(json.loads((out / "summary.json").read_text())["readings"])
    assert [len(claims) + 1] * (n_read + 1) in t.tables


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


def test_reproduce_refuses_a_bad_worker_count(tmp_path, capsys):
    from mrafsc.cli import main

    assert main(["reproduce", "--quick", "--workers", "0", "--out", str(tmp_path / "r")]) == 2
    assert "--workers must be >= 1" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
