"""The README and ``docs/`` against what exists and what runs.

* Every file path they quote exists (a repository path, a path inside the package, or a file of the
  repository named alone); outputs of the commands (``DIR/...``, ``out/...``, ``metrics.json``) are
  told apart by their folder or their name.
* Figures they quote that a command prints are checked by a test that runs the command:
  docs/mujoco.md's case 1 on the MuJoCo PUMA here (from the TOML block the page shows), the quick
  sweep's quantiles in tests/sweep/test_command.py (which runs it anyway), each through
  :func:`assert_quoted`.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from mrafsc.cli import main

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "mrafsc"
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

#: Folders and names under which the pages show what a command writes (not files of the repository).
OUTPUT_FOLDERS = ("DIR/", "out/", "../out/", "runs/", "reproduce-out/", "/tmp/", "case1/", "readings/", "chunks/")
OUTPUT_NAMES = {
    "metrics.json",
    "result.npz",
    "result.json",
    "summary.md",
    "summary.json",
    "manifest.json",
    "invocations.jsonl",
    "claims.json",
    "claims.md",
    "report.md",
    "case1.gif",
    "fig05.png",
    "fig13.png",
    "phi_sweep.png",
    "best_controller.toml",
    "pareto.png",
    "tune.json",
    "study.jsonl",
    "DIR/.mrafsc.lock",
}
_EXT = r"(?:toml|py|md|xml|urdf|json|jsonl|npz|png|svg|gif|txt|sh|csv)"
_INLINE = re.compile(r"`([^`\s]+)`")
_IN_BLOCK = re.compile(r"(?<![\w/.:~<-])((?:[\w.-]+/)+[\w.-]+\." + _EXT + r")\b")
_FENCE = re.compile(r"```[\w-]*\n(.*?)```", re.S)


def _quoted_paths(text: str) -> set[str]:
    """Paths a page quotes: inline code that looks like a path, and paths on the lines of code blocks."""
    found = set()
    for token in _INLINE.findall(text):
        token = token.rstrip(".,;:")
        if "(" in token or "=" in token or token.startswith(("http", "mrafsc:", "~", "/", "tcp:")):
            continue  # a call, a key = value, a URL, a packaged-model name, a home or system path
        if re.fullmatch(r"\.\w+", token):
            continue  # a suffix (`.gif`)
        if "/" in token or re.search(r"\." + _EXT + r"$", token):
            found.add(token)
    for block in _FENCE.findall(text):
        found.update(_IN_BLOCK.findall(block))
    return found


def _exists(token: str) -> bool:
    path = token.split("::", 1)[0]  # a pytest node id: the file, then the test
    if token.startswith(OUTPUT_FOLDERS) or path in OUTPUT_NAMES or "<" in path:
        return True
    if "/" not in path.rstrip("/"):  # a file named alone: somewhere in the repository
        hits = [p for p in ROOT.rglob(path) if ".venv" not in p.parts and ".git" not in p.parts]
        return bool(hits)
    for base in (ROOT, PACKAGE):
        if (base / path).exists():
            if "::" in token:
                test = token.split("::", 1)[1].split("[", 1)[0]
                return f"def {test}(" in (base / path).read_text()
            return True
    return False


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_quoted_path_exists(page):
    missing = sorted(t for t in _quoted_paths(page.read_text()) if not _exists(t))
    assert not missing, f"{page.relative_to(ROOT)} quotes paths that do not exist: {missing}"


def test_the_path_check_can_fail():
    assert _exists("src/mrafsc/cli.py") and _exists("plants/actuators.py") and _exists("fuzzy.py")
    assert _exists("tests/test_docs.py::test_the_path_check_can_fail")
    assert not _exists("experiments/cases/case9.toml") and not _exists("nowhere.py")
    assert not _exists("tests/test_docs.py::test_that_does_not_exist")
    assert _quoted_paths("see `docs/x.md` and\n```sh\nmrafsc run --config examples/y.toml\n```\n") == {
        "docs/x.md",
        "examples/y.toml",
    }


def assert_quoted(page: str, text: str) -> None:
    """Assert that ``page`` (relative to the repository) quotes ``text`` (white space as in Markdown:
    any run of spaces and line breaks is one space)."""
    body = " ".join((ROOT / page).read_text().split())
    want = " ".join(text.split())
    assert want in body, f"{page} does not quote what the command prints now: {want!r}"


def _toml_tables(text: str) -> dict[str, str]:
    """{table header: its text} of a TOML file written one table after another."""
    parts = re.split(r"(?m)^(?=\[[\w.]+\]\s*$)", text)
    return {p.split("\n", 1)[0].strip(): p for p in parts if p.startswith("[")}


def test_mujoco_page_case1_figures(tmp_path, capsys):
    """docs/mujoco.md: case 1 with its [plant] table replaced by the page's, run by ``mrafsc run``."""
    page = (ROOT / "docs" / "mujoco.md").read_text()
    intro = "Case 1 on the MuJoCo PUMA from the command line"
    block = _FENCE.search(page, page.index(intro))
    assert block is not None
    plant = block.group(1)
    assert plant.startswith("[plant]\n")
    case1 = (PACKAGE / "experiments" / "cases" / "case1.toml").read_text()
    tables = _toml_tables(case1)
    assert "[plant]" in tables
    (tmp_path / "case1_mujoco.toml").write_text(case1.replace(tables["[plant]"], plant + "\n"))
    assert main(["run", "--config", str(tmp_path / "case1_mujoco.toml"), "--out", str(tmp_path / "out")]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    rms = re.search(r"RMS joint error \[([^\]]+)\] deg", line)
    assert rms is not None, line
    assert "(compiled engine)" in line
    assert_quoted("docs/mujoco.md", f"reports RMS errors of {rms.group(1)} deg")


def test_own_arm_page_two_link_block(tmp_path, monkeypatch):
    """docs/own-arm.md's Python block for the two-link arm, run as written (in a scratch folder), and the
    values its comments quote (`# [0.27 0.19]`, `# [0.0107 0.0272] deg`) against what it computes."""
    import runpy

    page = (ROOT / "docs" / "own-arm.md").read_text()
    start = page.index("`examples/two_link.py` runs it through the same steps as `mrafsc run`")
    code = _FENCE.search(page, start)
    assert code is not None
    source = code.group(1)
    example = runpy.run_path(str(ROOT / "examples" / "two_link.py"), run_name="two_link_doc")
    monkeypatch.chdir(tmp_path)
    scope: dict[str, object] = {"loop_gain_scale": example["loop_gain_scale"]}
    quoted = {}
    lines = source.splitlines()
    for i, line in enumerate(lines):
        hit = re.search(r"^(\S.*?)\s+# \[([-\d. ]+)\]", line)
        if hit:  # the expression a comment quotes is evaluated after the lines before it have run
            quoted[i] = (hit.group(1), [float(v) for v in hit.group(2).split()])
    assert len(quoted) == 2, quoted
    done = 0
    for i, (expr, want) in sorted(quoted.items()):
        exec(compile("\n".join(lines[done:i]), "own-arm.md", "exec"), scope)  # noqa: S102 - the page's code
        got = np.asarray(eval(expr, scope))  # noqa: S307
        digits = [len(f"{w}".split(".")[1]) if "." in f"{w}" else 0 for w in want]
        shown = [round(float(g), d) for g, d in zip(got, digits, strict=True)]
        assert shown == want, f"docs/own-arm.md quotes {want} for {expr}; it computes {got.tolist()}"
        done = i + 1
    exec(compile("\n".join(lines[done:]), "own-arm.md", "exec"), scope)  # noqa: S102
    assert (tmp_path / "out" / "two_link" / "result.npz").is_file()
