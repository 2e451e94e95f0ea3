"""The README's generated blocks: replaced between their markers only, a missing or doubled block refused, and
the blocks the figures script writes are present in the README."""

from pathlib import Path

import pytest

from glfd_drake.errors import GlfdInputError
from glfd_drake.experiments import soundness
from glfd_drake.experiments.readme_results import markers, replace_block, update_readme

README = Path(__file__).resolve().parents[1] / "README.md"


def test_a_block_is_replaced_between_its_markers_and_nothing_else_changes(tmp_path):
    begin, end = markers("study")
    text = f"intro\n{begin}\nold numbers\n{end}\nafter {begin[:4]}\n"
    new = replace_block(text, "study", "new numbers\n")
    assert new == f"intro\n{begin}\nnew numbers\n{end}\nafter {begin[:4]}\n"
    assert replace_block(new, "study", "new numbers") == new  # idempotent
    path = tmp_path / "README.md"
    path.write_text(text)
    update_readme(path, {"study": "x"})
    assert path.read_text() == f"intro\n{begin}\nx\n{end}\nafter {begin[:4]}\n"


def test_missing_or_doubled_blocks_are_refused():
    begin, end = markers("soundness")
    with pytest.raises(GlfdInputError, match="soundness"):
        replace_block("no markers here", "soundness", "x")
    with pytest.raises(GlfdInputError, match="found 2"):
        replace_block(f"{begin}\n{end}\n{begin}\n{end}\n", "soundness", "x")


def test_the_readme_has_the_blocks_the_figures_script_writes():
    text = README.read_text()
    for name in ("study", "soundness"):
        begin, end = markers(name)
        assert text.count(begin) == 1 and text.count(end) == 1 and text.index(begin) < text.index(end)


def _result(scene, false_green, blind):
    metrics = {
        "demonstrations": 10,
        "green": 4,
        "flagged": 6,
        "confusion": {
            "green": {"reproduces": 3, "other_method_only": 1, "no_method": 0},
            "flagged": {"reproduces": 1, "other_method_only": 0, "no_method": 5},
        },
        "false_green": false_green,
        "recall": 1.0,
        "false_alarms": 1 / 6,
    }
    return {"scene": scene, "metrics": {"gui": metrics}, "blind_directions": {"gui": blind}}


def test_soundness_markdown_and_figure_show_every_scene(tmp_path):
    settings = dict(demos=10, seed=0, judges=["gui"], directions=100)
    results = [_result("/a/workbench_wall.yaml", 0.25, 0.0), _result("/b/turned.yaml", 0.0, 0.1)]
    text = soundness.results_markdown(results, settings)
    assert "| workbench_wall.yaml | 3 / 1 / 0 | 1 / 0 / 5 | 25.0% | 100.0% | 16.7% | 0.0% | - |" in text
    assert "| turned.yaml |" in text and "10 random demonstrations per scene" in text
    path = soundness.plot_soundness(results, settings, tmp_path / "soundness.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
