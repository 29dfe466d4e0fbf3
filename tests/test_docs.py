"""The README's setup and test commands are the ones CI runs."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ci_runs_the_readme_setup_and_test_commands_verbatim():
    readme = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```bash\n(.*?)\n```", readme, flags=re.S)
    setup, test = blocks[0].strip(), blocks[1].strip()
    ci_lines = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert setup in ci_lines and test in ci_lines
    assert ci_lines.index(setup) < ci_lines.index(test)


# -- the docs: built by MkDocs, short pages, generated blocks that match their sources -------

DOCS = ROOT / "docs"


def test_the_docs_build_with_no_warning(tmp_path):
    # strict: a broken link or anchor, a page missing from the nav or a nav entry without a
    # page fails the build (mkdocs.yml's validation)
    import subprocess
    import sys

    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
        cwd=ROOT, capture_output=True, text=True, env={**__import__("os").environ,
                                                        "NO_MKDOCS_2_WARNING": "1"},
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "site" / "reference" / "configuration" / "index.html").exists()


def test_the_readme_and_every_page_are_short():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 200
    long = {p.relative_to(DOCS).as_posix(): n for p in DOCS.rglob("*.md")
            if (n := len(p.read_text().splitlines())) > 300}  # fmt: skip
    assert long == {}


def test_every_generated_block_is_what_its_source_gives_today(monkeypatch):
    # the configuration reference from the models, the tables and the README's time from the
    # committed records
    from cogapp import Cog

    monkeypatch.chdir(ROOT)  # the blocks read the records by paths from the repository root
    pages = [p for p in [ROOT / "README.md", *DOCS.rglob("*.md")] if "[[[cog" in p.read_text()]
    assert {DOCS / "reference" / "configuration.md", ROOT / "README.md"} <= set(pages)
    stale = []
    for page in pages:
        cog = Cog()
        cog.options.check = True
        cog.options.verbosity = 0
        if cog.main(["cog", "--check", "-I", str(ROOT), str(page)]) != 0:
            stale.append(page.relative_to(ROOT).as_posix())
    assert stale == [], f"stale: {stale}; regenerate with .venv/bin/cog -r -I . {' '.join(stale)}"


def test_the_readmes_picture_is_what_its_command_draws_from_the_records(tmp_path):
    # the caption's command, run as written (its glob expanded, its --out in a scratch folder)
    import glob
    import shlex
    import subprocess
    import sys

    import numpy as np
    from PIL import Image

    caption = re.search(r"by `(python -m benchmarks\.report\.plot_curves[^`]*)`", ROOT.joinpath(
        "README.md").read_text(), flags=re.S)  # fmt: skip
    assert caption is not None, "the README's picture names the command that draws it"
    args = shlex.split(caption.group(1).replace("\n", " "))
    out = args.index("--out") + 1
    picture, args[out] = ROOT / args[out], str(tmp_path / "curve.png")
    runs = [x for a in args[3:] for x in (sorted(glob.glob(a, root_dir=ROOT)) if "*" in a else [a])]
    result = subprocess.run([sys.executable, *args[1:3], *runs], cwd=ROOT, capture_output=True,
                            text=True)  # fmt: skip
    assert result.returncode == 0, result.stderr
    drawn, committed = (np.asarray(Image.open(p).convert("RGB")) for p in (tmp_path / "curve.png",
                                                                           picture))  # fmt: skip
    assert drawn.shape == committed.shape
    assert (drawn != committed).any(axis=-1).mean() < 0.001  # the same picture, pixel for pixel


# a paired difference with its interval, as benchmarks/report/wording.py writes one
INTERVAL = re.compile(r"[+-]\d+(?:\.\d+)? \[[+-]\d+(?:\.\d+)?, [+-]\d+(?:\.\d+)?\]")


def outside_generated_blocks(text: str) -> list[tuple[int, str]]:
    """The lines of a page outside its cog blocks (and their output), numbered."""
    lines, inside = [], False
    for number, line in enumerate(text.splitlines(), 1):
        if "[[[cog" in line:
            inside = True
        if not inside:
            lines.append((number, line))
        if "[[[end]]]" in line:
            inside = False
    return lines


def test_no_interval_is_written_by_hand():
    # a finding's interval comes from the records through the report generator, in a generated
    # block; one typed into the prose goes stale when the records change
    pages = [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]
    hand = [f"{page.relative_to(ROOT)}:{n}: {line.strip()}" for page in pages
            for n, line in outside_generated_blocks(page.read_text())
            if INTERVAL.search(line)]  # fmt: skip
    assert hand == []
    # the check itself: an interval in prose is found, one in a block's output is not
    page = "a +1.40 [+0.29, +2.51]\n<!-- [[[cog\nx\n]]] -->\n-0.5 [-1.0, +0.1]\n<!-- [[[end]]] -->"
    assert [n for n, line in outside_generated_blocks(page) if INTERVAL.search(line)] == [1]


# an interval's verdict in words: what the generator says of it (wording.verdict), never typed
VERDICT = re.compile(
    r"\bnot resolved\b|\b(?:includes|excludes) (?:zero|0)\b"
    r"|interval (?:is )?(?:above|below) (?:zero|0)"
    r"|\bresolved (?:higher|lower|earlier|later|faster|slower|smaller|larger|more|fewer)\b",
    re.IGNORECASE,
)


def hand_verdicts(text: str) -> list[int]:
    """The lines outside generated blocks that state an interval's verdict; a line that
    defines the word (quotes "not resolved") is not one."""
    return [n for n, line in outside_generated_blocks(text)
            if VERDICT.search(line) and '"not resolved' not in line]  # fmt: skip


def test_no_verdict_is_written_by_hand():
    # a verdict ("not resolved", "an interval above zero") is the generator's reading of an
    # interval in the records; typed into the prose it outlives the records it was read from
    pages = [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]
    hand = [f"{page.relative_to(ROOT)}:{n}" for page in pages
            for n in hand_verdicts(page.read_text())]  # fmt: skip
    assert hand == []
    page = (
        'TD3 is not resolved\n"not resolved" means the interval includes zero\n'
        "<!-- [[[cog\nx\n]]] -->\nthe mean, not resolved\n<!-- [[[end]]] -->\n"
        "an interval above zero"
    )
    assert hand_verdicts(page) == [1, 8]
