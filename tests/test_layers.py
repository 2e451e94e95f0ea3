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
    upward = {
        str(path.relative_to(PACKAGE)): sorted(
            name for name in _imported_modules(path) if name.startswith(UPPER_LAYERS)
        )
        for path in modules
    }
    assert {module: names for module, names in upward.items() if names} == {}


CORES = (
    "glfd_drake.collision",
    "glfd_drake.kinematics",
    "glfd_drake.taskspace",
    "glfd_drake.gha",
    "glfd_drake.cdmp",
    "glfd_drake.reproduction",
    "glfd_drake.robot_programs",
    "glfd_drake.guidance",
    "glfd_drake.tool_status",
    "glfd_drake.guidance_verdict",
    "glfd_drake.demo",
    "glfd_drake.scenario",
    "glfd_drake.sawyer_model",
    "glfd_drake.quaternions",
    "glfd_drake.atomic_files",
    "glfd_drake.errors",
    "glfd_drake.input_files",
    "glfd_drake.size_limits",
    "glfd_drake.interrupts",
    "glfd_drake.fixed_geometry",
)
ABOVE_THE_CORES = ("glfd_drake.systems", "glfd_drake.visualization") + UPPER_LAYERS


def _package_modules() -> dict[str, Path]:
    modules = {}
    for path in PACKAGE.rglob("*.py"):
        if "__pycache__" in path.parts:
            continue
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        modules[name] = path
    return modules


def test_numerical_cores_import_nothing_above_them():
    modules = _package_modules()
    upward = {
        name: sorted(imported for imported in _imported_modules(path) if imported.startswith(ABOVE_THE_CORES))
        for name, path in modules.items()
        if name.startswith(CORES)
    }
    assert len(upward) > 20
    assert {name: found for name, found in upward.items() if found} == {}


def test_the_package_has_no_import_cycle():
    modules = _package_modules()
    graph = {
        name: {imported for imported in _imported_modules(path) if imported in modules and imported != name}
        for name, path in modules.items()
    }
    # Tarjan's strongly connected components: any component of more than one module is a cycle.
    index, low, stack, on_stack, cycles, counter = {}, {}, [], set(), [], [0]

    def connect(module):
        index[module] = low[module] = counter[0]
        counter[0] += 1
        stack.append(module)
        on_stack.add(module)
        for target in sorted(graph[module]):
            if target not in index:
                connect(target)
                low[module] = min(low[module], low[target])
            elif target in on_stack:
                low[module] = min(low[module], index[target])
        if low[module] == index[module]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == module:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for module in sorted(graph):
        if module not in index:
            connect(module)
    assert cycles == []
