"""The wheel ships every subpackage and every model file (pyproject lists packages explicitly)."""

import fnmatch
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _setuptools_config():
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def test_every_glfd_drake_subpackage_is_listed_for_the_wheel():
    listed = set(_setuptools_config()["packages"])
    on_disk = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for init in (ROOT / "glfd_drake").rglob("__init__.py")
        if "__pycache__" not in init.parts
    }
    assert on_disk - listed == set(), "add these to [tool.setuptools] packages in pyproject.toml"


def test_every_model_file_matches_the_models_package_data():
    config = _setuptools_config()
    assert config["package-dir"]["glfd_drake.models"] == "models"
    assert "glfd_drake.models" in config["packages"]
    patterns = config["package-data"]["glfd_drake.models"]
    model_files = [
        path.relative_to(ROOT / "models").as_posix()
        for path in (ROOT / "models").rglob("*")
        if path.is_file() and "__pycache__" not in path.parts
    ]
    assert model_files
    unshipped = [
        name
        for name in model_files
        if not any(
            fnmatch.fnmatch(name, pattern) or fnmatch.fnmatch(name, pattern.replace("**/", "")) for pattern in patterns
        )
    ]
    assert unshipped == []
