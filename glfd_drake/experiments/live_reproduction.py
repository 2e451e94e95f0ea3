"""`glfd guide --reproduce`: the live page's Learn button, the verdict in words and in the view, the session's end.

The diagram (`diagrams.build_demonstrate_and_reproduce_diagram`) learns, retimes and reproduces by itself;
this is what the session loop adds between simulation steps: it feeds the button's clicks to the diagram's
``learn`` input, reports each newly learnt model's verdict (printed and as head-up text), and says how long
a session with a source that ends must run (until the learnt motion has been played).
"""

from __future__ import annotations

import math

from glfd_drake.reproduction.retiming import describe_retiming
from glfd_drake.visualization.meshcat_text import SetHudText

#: The live page's button that ends the demonstration: learn the CDMP now and reproduce it.
LEARN_BUTTON = "Learn CDMP and reproduce"
#: Seconds a session waits for the learner after its source ended, and keeps showing the end of the motion.
_GRACE = 1.0
#: The head-up text lines of the verdict (below the guidance status and legend).
_VERDICT_LINES = (6, 7)


class LiveReproduction:
    """Between steps of a `build_demonstrate_and_reproduce_diagram` session: button in, verdict out."""

    def __init__(self, diagram, root_context, meshcat=None):
        self._diagram = diagram
        self._context = root_context
        self._meshcat = meshcat
        self._learn = diagram.GetInputPort("learn")
        self._learn.FixValue(root_context, [0.0])
        self._clicks = 0
        self._version = 0
        self._error = None
        if meshcat is not None:
            meshcat.AddButton(LEARN_BUTTON)

    @property
    def learnt(self):
        """The `LearntCdmp` the diagram plays (version 0 before the first)."""
        return self._diagram.GetOutputPort("model").Eval(self._context)

    def Poll(self) -> list[str]:
        """Feeds new button clicks to the learner; returns messages for a newly learnt model."""
        if self._meshcat is not None:
            clicks = self._meshcat.GetButtonClicks(LEARN_BUTTON)
            if clicks != self._clicks:
                self._clicks = clicks
                self._learn.FixValue(self._context, [float(clicks)])
        learnt = self.learnt
        learner = self._diagram.GetSubsystemByName("cdmp_learner")
        attempt = learner.GetLearntCdmp(learner.GetMyContextFromRoot(self._context))
        messages = []
        if (
            attempt.error is not None
            and attempt.version == self._version
            and attempt.error != getattr(self, "_error", None)
        ):
            self._error = attempt.error
            messages.append(f"not learnt: {attempt.error}")
        if learnt.version == self._version:
            return messages
        self._version = learnt.version
        messages += self._Verdict(learnt)
        return messages

    def _Verdict(self, learnt) -> list[str]:
        report = learnt.report
        lines = [
            f"learnt a CDMP from {learnt.num_samples} samples at t = {learnt.learnt_at:.2f} s "
            f"({learnt.model.n_kernels} kernels, {learnt.model.tau:.2f} s); the ghost UR5 reproduces it"
        ]
        if report is not None:
            lines.append(report.describe())
            if report.retiming:
                lines.append(describe_retiming(report.retiming))
        if learnt.error is not None:
            lines.append(learnt.error)
        if self._meshcat is not None and report is not None:
            verdict = "REPRODUCIBLE" if report.reproducible else "NOT REPRODUCIBLE"
            reasons = ", ".join(sorted(report.reason_counts)) if report.failures else ""
            SetHudText(
                self._meshcat,
                "reproduction_verdict",
                f"reproduction: {verdict} {reasons}".strip(),
                line=_VERDICT_LINES[0],
            )
            if report.retiming:
                timing = report.retiming
                SetHudText(
                    self._meshcat,
                    "reproduction_timing",
                    f"retimed: {timing['original_duration']:.2f} s to {timing['duration']:.2f} s",
                    line=_VERDICT_LINES[1],
                )
        return lines

    def EndTime(self, source_end: float | None) -> float | None:
        """When a session whose source ends at `source_end` is done: after the learnt motion has played.

        None for a live source (the session runs until Ctrl-C, and can learn again).
        """
        if source_end is None:
            return None
        start = float(self._diagram.GetOutputPort("motion_start").Eval(self._context)[0])
        if start < 0.0:
            learner = self._diagram.GetSubsystemByName("cdmp_learner")
            if learner.GetLearntCdmp(learner.GetMyContextFromRoot(self._context)).error is not None:
                return source_end  # nothing to learn from: stop
            return max(source_end, self._context.get_time()) + _GRACE
        rollout = self._diagram.GetSubsystemByName("cdmp_rollout")
        duration = rollout.GetMotionDuration(rollout.GetMyContextFromRoot(self._context))
        return start + (duration if math.isfinite(duration) else 0.0) + _GRACE

    def ExitCode(self) -> int:
        """0 when the learnt motion is reproducible (or nothing was learnt), 3 when it is not."""
        report = self.learnt.report
        return 3 if report is not None and not report.reproducible else 0
