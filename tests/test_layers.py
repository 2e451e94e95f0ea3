"""The house's arrows point down: Drake systems and drawing modules never import the layers above them.

cli -> experiments -> diagrams -> systems/visualization -> cores. The imports are read from the source (every
`import` statement, function-local ones included), so a lazy import cannot hide an arrow that runs back up.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "glfd_drake"
UPPER_LAYERS = ("glfd_drake.diagrams", "glfd_drake.experiments", "glfd_drake.cli")


def _imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def _modules_of(layer: str) -> list[Path]:
    return sorted(path for path in (PACKAGE / layer).rglob("*.py") if "__pycache__" not in path.parts)


def test_imported_modules_sees_function_local_imports(tmp_path):
    module = tmp_path / "drawing.py"
    module.write_text("import numpy\n\ndef draw():\n    from glfd_drake import diagrams\n")
    assert "glfd_drake.diagrams" in _imported_modules(module)


@pytest.mark.parametrize("layer", ["systems", "visualization"])
def test_systems_and_drawing_modules_import_no_diagram_builder_experiment_or_cli(layer):
    modules = _modules_of(layer)
    assert modules
    upward = {str(path.relative_to(PACKAGE)): sorted(name for name in _imported_modules(path)
                                                    if name.startswith(UPPER_LAYERS))
              for path in modules}
    assert {module: names for module, names in upward.items() if names} == {}
