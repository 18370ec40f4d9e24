"""Control is a library below guidance: no module of autopilot/control imports guidance,
the vehicle process, sim or any tool (read from the source, so a lazy import counts too)."""

import ast
from pathlib import Path

CONTROL = Path(__file__).resolve().parents[1] / "autopilot" / "control"
FORBIDDEN = ("autopilot.guidance", "autopilot.vehicle", "autopilot.mission", "sim",
             "gcs_tools", "experiments", "pymavlink", "socket", "time")


def imported(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def test_control_imports_no_guidance_process_or_io():
    files = sorted(CONTROL.glob("*.py"))
    assert any(f.name == "controller.py" for f in files)
    bad = {f.name: sorted(n for n in imported(f)
                          if any(n == m or n.startswith(m + ".") for m in FORBIDDEN))
           for f in files}
    assert not {k: v for k, v in bad.items() if v}


def test_guidance_references_implement_the_control_protocol():
    from autopilot.control.reference import Reference
    from autopilot.guidance import analytic
    assert analytic.Reference is Reference
    ref: Reference = analytic.paper_reference("line")
    assert ref.sample(2.0).xd == 0.5 * 2.0 + 1.0       # xd = 0.5 t + 1 (section 5)
