"""The shape of glfd_drake.gha: no import cycle, lazy imports only where a comment says why, no pydrake on load.

Oracles: the modules' own source (parsed with `ast`, not imported) and `sys.modules` of a fresh interpreter.
"""

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

GHA = Path(__file__).parent.parent / "glfd_drake" / "gha"


def _imported_modules(node):
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    if node.module == "glfd_drake.gha":  # from glfd_drake.gha import map_build
        return [f"glfd_drake.gha.{alias.name}" for alias in node.names]
    return [node.module]


def _gha_sources():
    return {path.stem: path.read_text() for path in sorted(GHA.glob("*.py"))}


def test_gha_modules_import_each_other_without_a_cycle():
    sources = _gha_sources()
    imports = {}
    for name, source in sources.items():
        imports[name] = set()
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for module in _imported_modules(node):
                    if module.startswith("glfd_drake.gha."):
                        imports[name].add(module.split(".")[2])
    assert imports["region"] >= {"map_build", "map_file", "object_updates"}
    # Depth-first search for a path back to where it started (module-level and function-local imports).
    cycles = []

    def visit(module, path):
        for target in sorted(imports.get(module, ())):
            if target == path[0]:
                cycles.append(path + [target])
            elif target not in path:
                visit(target, path + [target])

    for module in imports:
        visit(module, [module])
    assert cycles == []


def test_every_function_local_import_in_gha_says_why_it_is_lazy():
    unexplained = []
    for name, source in _gha_sources().items():
        lines = source.splitlines()
        for node in ast.walk(ast.parse(source)):
            if not isinstance(node, (ast.Import, ast.ImportFrom)) or node.col_offset == 0:
                continue
            # The reason is on the import's line or in the comment above its group of imports.
            row = node.lineno - 1
            explained = "lazy" in lines[row].lower()
            while not explained and row > 0:
                row -= 1
                text = lines[row].strip()
                if text.startswith("#"):
                    explained = "lazy" in text.lower()
                elif not (text == "" or text.startswith(("from ", "import "))):
                    break
            if not explained:
                unexplained.append(f"{name}.py:{node.lineno}")
    assert unexplained == []


def test_loading_inspecting_and_querying_a_map_does_not_import_pydrake(tmp_path):
    # A map file written by this package's own writer, with no scenario recorded (so none is loaded).
    script = textwrap.dedent(f"""
        import sys
        import numpy as np
        from glfd_drake import cli
        from glfd_drake.gha.region import MAP_FORMAT_VERSION, GhaMap

        poses = np.tile(np.eye(4), (3, 1, 1))
        poses[:, 0, 3] = [0.0, 0.1, 0.2]
        gha_map = GhaMap(poses, np.zeros((3, 6)), [0, 0, -1], [True, True, False], [0, 0, 1], [[0, 1]],
                         dict(format_version=MAP_FORMAT_VERSION, task_space=dict(step=0.1)))
        path = gha_map.save({str(tmp_path / "tiny")!r})
        loaded = GhaMap.load(path)
        index, _, _ = loaded.nearest_mapped(poses[2])
        assert loaded.scenario is None and index.tolist() == [1], index
        assert cli.main(["inspect", str(path)]) == 0
        print("pydrake modules:", sorted(m for m in sys.modules if m.split(".")[0] == "pydrake"))
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "R* coverage: 2 / 3" in result.stdout
    assert "pydrake modules: []" in result.stdout
