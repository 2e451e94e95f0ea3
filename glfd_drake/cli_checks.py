"""What every `glfd` subcommand checks before it starts working: numeric options, output paths, inputs.

A subcommand declares, next to its arguments, which numeric options have which range, which arguments are
input files and which are output files or directories (`declare_checks`); `check_arguments` runs all of it
before the subcommand loads anything, so that an hour-long map build never ends on an unwritable output,
an output path that names an input never overwrites it, and `--resample 0` or `--standoff nan` is a message,
not a traceback. Every failure is a `GlfdInputError` naming the option and the value (exit code 2).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path

from glfd_drake.atomic_files import check_output_directory, check_output_file
from glfd_drake.errors import GlfdInputError

__all__ = [
    "NumberRule",
    "positive",
    "non_negative",
    "at_least",
    "finite",
    "declare_checks",
    "check_arguments",
]


@dataclasses.dataclass(frozen=True)
class NumberRule:
    """The range of a numeric option: finite, above a bound (inclusive or not), at most a bound.

    Attributes:
        minimum: the lower bound, or None.
        minimum_inclusive: whether the lower bound itself is allowed.
        maximum: the upper bound (a size limit: refuses absurd requests before anything is allocated), or None.
    """

    minimum: float | None = None
    minimum_inclusive: bool = True
    maximum: float | None = None

    def problem(self, value) -> str | None:
        """What is wrong with `value` ("must be positive"), or None when it is in range."""
        if isinstance(value, float) and not math.isfinite(value):
            return f"must be {self.describe()}" if self.describe() != "finite" else "must be finite"
        if self.minimum is not None and (
            value < self.minimum or (value == self.minimum and not self.minimum_inclusive)
        ):
            return f"must be {self.describe()}"
        if self.maximum is not None and value > self.maximum:
            return f"must be {self.describe()} (larger requests are refused before any memory is allocated)"
        return None

    def describe(self) -> str:
        if self.minimum == 0 and not self.minimum_inclusive:
            text = "positive"
        elif self.minimum == 0:
            text = ">= 0"
        elif self.minimum is not None:
            text = f"at least {self.minimum:g}" if self.minimum_inclusive else f"above {self.minimum:g}"
        else:
            text = "finite"
        if self.maximum is not None:
            text += f" and at most {self.maximum:g}"
        return text


def positive(maximum: float | None = None) -> NumberRule:
    """Finite and > 0 (periods, rates, durations, steps)."""
    return NumberRule(0.0, False, maximum)


def non_negative(maximum: float | None = None) -> NumberRule:
    """Finite and >= 0 (seeds, margins, settle times, counts that may be zero)."""
    return NumberRule(0.0, True, maximum)


def at_least(minimum: float, maximum: float | None = None) -> NumberRule:
    """Finite and >= `minimum` (counts)."""
    return NumberRule(minimum, True, maximum)


def finite() -> NumberRule:
    """Any finite number."""
    return NumberRule()


@dataclasses.dataclass(frozen=True)
class _DeclaredChecks:
    numbers: tuple  # (dest, flag, NumberRule)
    inputs: tuple  # callables args -> [(label, path)]
    outputs: tuple  # callables args -> [(label, path)]
    output_directories: tuple  # callables args -> [(label, path)]


def _action_for(parser, name: str):
    """The argparse action of an option string ("--dt") or a positional's name ("map")."""
    for action in parser._actions:
        if name in action.option_strings or (not action.option_strings and action.dest == name):
            return action
    raise ValueError(f"{parser.prog}: no argument {name!r} to declare a check for")


def _paths_of(parser, item) -> Callable:
    """A callable args -> [(label, Path)] for an argument name, or `item` itself when it is callable."""
    if callable(item):
        return item
    action = _action_for(parser, item)
    label = max(action.option_strings, key=len) if action.option_strings else action.dest

    def paths(args):
        value = getattr(args, action.dest, None)
        values = value if isinstance(value, list) else [value]
        return [(label, Path(v)) for v in values if v is not None]

    return paths


def declare_checks(
    parser,
    numbers: dict | None = None,
    inputs: Sequence = (),
    outputs: Sequence = (),
    output_directories: Sequence = (),
):
    """Records what `check_arguments` verifies for this subcommand before it runs.

    Args:
        parser: the subcommand's parser (its arguments already added).
        numbers: {option string: NumberRule}, e.g. {"--dt": positive()}.
        inputs: the input files: option strings / positional names, or callables args -> [(label, Path)]
            (e.g. the file inside ``--source replay:FILE``). No output may name one of them.
        outputs: the output files, the same way. Each must be creatable (its folder writable, the path not a
            directory) and differ from every input and every other output.
        output_directories: output directories: an existing directory or one that can be created.

    Returns:
        The parser.
    """
    rules = []
    for flag, rule in (numbers or {}).items():
        rules.append((_action_for(parser, flag).dest, flag, rule))
    parser.set_defaults(
        _checks=_DeclaredChecks(
            tuple(rules),
            tuple(_paths_of(parser, item) for item in inputs),
            tuple(_paths_of(parser, item) for item in outputs),
            tuple(_paths_of(parser, item) for item in output_directories),
        )
    )
    return parser


def _format(value) -> str:
    return repr(value) if isinstance(value, float) else str(value)


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return Path(os.path.abspath(a)) == Path(os.path.abspath(b))


def check_arguments(args) -> None:
    """Runs the checks the subcommand declared with `declare_checks` (nothing when it declared none).

    Raises:
        GlfdInputError: naming the option and its value: a number out of range, an output that cannot be
            written, names an input, or is named twice.
    """
    checks = getattr(args, "_checks", None)
    if checks is None:
        return
    for dest, flag, rule in checks.numbers:
        value = getattr(args, dest, None)
        if value is None:
            continue
        problem = rule.problem(value)
        if problem:
            raise GlfdInputError(f"{flag} {problem}, got {_format(value)}")
    inputs = [item for paths in checks.inputs for item in paths(args)]
    outputs = [item for paths in checks.outputs for item in paths(args)]
    for label, path in outputs:
        for input_label, input_path in inputs:
            if _same_file(path, input_path):
                raise GlfdInputError(
                    f"{label} {path}: is the input {input_label} {input_path}; refusing to overwrite an input "
                    f"(write to another file)"
                )
        check_output_file(path, label)
    for index, (label, path) in enumerate(outputs):
        for other_label, other in outputs[index + 1 :]:
            if _same_file(path, other):
                raise GlfdInputError(f"{label} and {other_label} both name {path}; give each output its own file")
    for paths in checks.output_directories:
        for label, path in paths(args):
            for input_label, input_path in inputs:
                if _same_file(path, input_path):
                    raise GlfdInputError(f"{label} {path}: is the input {input_label}; give a directory")
            check_output_directory(path, label)
