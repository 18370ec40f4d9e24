"""The documentation against the repository: README size and quick start, links, the
generated parameter table."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
PAGES = [README, *DOCS]
QUICK_START = ["pip install -e . && auv-run", "pip install -e '.[test]' && python -m pytest"]

_LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)")
_FENCE = re.compile(r"^```.*?^```", re.S | re.M)
_CODE_PATH = re.compile(
    r"`((?:autopilot|sim|gcs_tools|experiments|tests|benchmarks|missions|docs|\.ci)/[^`\s*]*)`")


def _gen_params():
    spec = importlib.util.spec_from_file_location("gen_params", ROOT / "docs" / "gen_params.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _prose(path: Path) -> str:
    """The page without its fenced code blocks (commands there are not links)."""
    return _FENCE.sub("", path.read_text(encoding="utf-8"))


def _slug(heading: str) -> str:
    """GitHub's anchor for a Markdown heading."""
    text = heading.strip().lower().replace("`", "")
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    return {_slug(m.group(1)) for m in re.finditer(r"^#{1,6} (.+)$", _prose(path), re.M)}


def test_slug_matches_github():
    assert _slug("Live in Foxglove or Lichtblick: `auv-gcs live`") == \
        "live-in-foxglove-or-lichtblick-auv-gcs-live"
    assert _slug("Deviations from the paper, and why") == "deviations-from-the-paper-and-why"


def test_readme_at_most_10_kib():
    size = len(README.read_bytes())
    assert size <= 10_240, f"README.md is {size} bytes"


def test_quick_start_is_the_two_commands():
    text = README.read_text(encoding="utf-8")
    section = text.split("## Quick start", 1)[1]
    block = re.search(r"```bash\n(.*?)```", section, re.S)
    assert block is not None
    assert block.group(1).strip().splitlines() == QUICK_START


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(page: Path):
    broken = []
    links = _LINK.findall(_prose(page))
    for target in links:
        if re.match(r"[a-z][a-z0-9+.-]*:", target):   # http:, https:, mailto:
            continue
        path_part, _, anchor = target.partition("#")
        dest = (page.parent / path_part).resolve() if path_part else page
        if not dest.is_relative_to(ROOT) or not dest.exists():
            broken.append(f"{target}: no such file in the repository")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            broken.append(f"{target}: no heading #{anchor} in {dest.relative_to(ROOT)}")
    assert not broken, f"{page.name}: " + "; ".join(broken)
    assert links or page != README


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_quoted_repository_paths_exist(page: Path):
    """A path such as `autopilot/control/` or `tests/test_sitl_e2e.py` names a real file."""
    missing = sorted({p for p in _CODE_PATH.findall(page.read_text(encoding="utf-8"))
                      if not (ROOT / p.rstrip("/")).exists()})
    assert not missing, f"{page.name}: {missing}"


def test_parameter_table_is_generated_from_the_code():
    gen = _gen_params()
    text = gen.PARAMS_MD.read_text(encoding="utf-8")
    assert gen.current_block(text) == gen.markdown_table(), (
        "docs/parameters.md: the parameter table is out of date; run python docs/gen_params.py "
        "--write")


def test_parameter_table_is_on_one_page():
    """Only docs/parameters.md holds the generated block: a copy elsewhere would go stale."""
    gen = _gen_params()
    holders = [page.name for page in PAGES if gen.BEGIN in page.read_text(encoding="utf-8")]
    assert holders == [gen.PARAMS_MD.name]


def test_parameter_table_lists_every_parameter_of_the_vehicle():
    gen = _gen_params()
    settings, table = gen.default_table()
    rows = [line for line in gen.markdown_table().splitlines()[2:]]
    names = [re.match(r"\| `([A-Z0-9_]+)` \|", row).group(1) for row in rows]
    assert names == [spec.name for spec in table.specs]
    assert len(names) == len(table) and len(set(names)) == len(names)
    # The defaults column is what the vehicle reports, e.g. the paper's TSMC W2 = 0.15.
    row = dict(zip(names, rows, strict=True))
    assert "| 0.15 |" in row["TSMC_W2"] and "`laws[tsmc].gains.W2`" in row["TSMC_W2"]
    assert "`laws[*].kinematics.kx`" in row["KIN_KX"]


def test_parameter_table_rewrite_in_place(tmp_path: Path):
    gen = _gen_params()
    stale = f"intro\n\n{gen.BEGIN}\n\n| old |\n\n{gen.END}\n\nafter\n"
    fresh = gen.replace_block(stale, gen.markdown_table())
    assert fresh.startswith("intro\n\n") and fresh.endswith(f"{gen.END}\n\nafter\n")
    assert gen.current_block(fresh) == gen.markdown_table()
    assert gen.replace_block(fresh, gen.markdown_table()) == fresh
