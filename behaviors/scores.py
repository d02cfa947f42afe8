"""The docking-condition score system (paper III-C): checkers and the node that combines them.

A checker is a leaf that outputs a ``score`` in [0, 1] and returns SUCCESS; boolean conditions
give 0.0 or 1.0, a learned detector any probability.  ``DockingConditions`` ticks every checker
child each tick and compares their scores with a threshold: with none, all must be 1.0 (the
paper's default); ``mode: sum`` compares the sum, ``mode: probability`` the sum over the
number of checkers.  Each score is also published in the run's root blackboard as
``score_<node name>`` (e.g. ``score_MarkerVisibility``), for the tree, the summary and the
recording.

Adding a checker: subclass :class:`ScoreChecker`, implement :meth:`ScoreChecker.score`, register.
"""

from __future__ import annotations

import math
import re
from collections.abc import Collection, Mapping, Sequence
from typing import Any, cast

import numpy as np
from icedock.behaviors.docking import (
    STAGE,
    DockingState,
    nose_in_dock,
    publish_state,
    stage_epoch,
)
from icedock.behaviors.node import (
    ActionNode,
    BtNode,
    ControlNode,
    Execution,
    MissionError,
    NodeArgs,
    Status,
)
from icedock.behaviors.ports import Choice, Float, Int, input_port, output_port
from icedock.behaviors.registry import register
from icedock.config import Diagnostic

CONDITIONS = "@docking_conditions"  # the last tick's scores, "name=score,..."


def score_key(name: str) -> str:
    """The root-blackboard entry a checker called ``name`` publishes its score in."""
    return "@score_" + re.sub(r"\W", "_", name)


class ScoreChecker(ActionNode):
    """A docking-condition checker: :meth:`score` each tick, published, then SUCCESS."""

    def __init__(self, args: NodeArgs, children: Sequence[BtNode] = ()) -> None:
        super().__init__(args, children)
        # the last score and how many were made: a recording plots a score when it is made,
        # not the entry's old value while nothing checks
        self.last_score, self.scored = 0.0, 0

    @classmethod
    def published(cls, name: str) -> set[str]:
        """``score_<name>``, which :meth:`tick` writes."""
        return {score_key(name)}

    def restart(self) -> None:
        """A new docking stage begins (its DockingConditions starts afresh): forget history."""

    def score(self) -> float:
        """This tick's score; clipped to [0, 1] when published."""
        raise NotImplementedError

    def on_start(self) -> Status:
        """Score, clip to [0, 1], publish in ``score`` (if connected) and ``score_<name>``, and
        succeed: a low score is for DockingConditions to judge, not a failure."""
        self.last_score = float(np.clip(self.score(), 0.0, 1.0))
        self.scored += 1
        self.set_output("score", self.last_score)
        self.scope.set(score_key(self.name), self.last_score)
        return Status.SUCCESS


SCORE = output_port("score", Float(min=0.0, max=1.0), description="the score, 0..1", required=False)


@register
class MarkerVisibility(ScoreChecker):
    """1.0 when the tag is in the newest camera frame, else it drops by decay for each frame
    without it.

    The decay counts camera frames (``context.detections``), not ticks: a tree ticked faster or
    slower than the camera sees the same score.  Each frame with the tag sets the score back to
    1.0; each one without takes ``decay`` off, down to 0.  Closer to the docking goal than
    ``blind_range_m`` (the nose, on the estimate) a frame without the tag takes nothing off:
    the centre tag fills the view and no longer decodes there (below 0.5 m), so its absence
    says nothing.  Set it to 0 for a tag that stays decodable to the end.

    ``acquire_range_m`` (0, the paper's rule, by default): in turbid water the tag comes into
    view only some metres out, closer than where docking starts, and near the edge of the
    visibility it decodes in one frame and not the next.  Further from the goal than this, a
    frame without it takes nothing off, so the vehicle approaches on its estimate (the
    Glideslope keeps it in the cone); from there on the decay holds: the tag must be in view by
    ``acquire_range_m``.
    """

    SERVICES = ("detections", "localization", "dock", "body")
    PORTS = (
        input_port(
            "tag_id",
            Int(min=0, max=586),
            default=0,
            description="the tag to look for (0: the centre tag)",
        ),
        input_port(
            "decay",
            Float(min=0.0, max=1.0),
            default=0.1,
            unit="1/frame",
            description="score lost per frame without the tag",
        ),
        input_port(
            "blind_range_m",
            Float(min=0.0),
            default=0.6,
            unit="m",
            description="nose this close to the docking goal: frames without the tag do not count"
            " (too close to decode)",
        ),
        input_port(
            "acquire_range_m",
            Float(min=0.0),
            default=0.0,
            unit="m",
            description="nose further than this from the goal: frames without the tag do not"
            " count (turbid water; 0: in view from the start)",
        ),
        SCORE,
    )

    def __init__(self, args: NodeArgs, children: Sequence[BtNode] = ()) -> None:
        super().__init__(args, children)
        # a tag the told dock does not carry would abort every docking at its first frames
        # (a dock told of no tags at all, a tagless scenario, leaves it to the run)
        told = getattr(getattr(self.context, "dock", None), "tag_ids", None)
        tag = args.inputs.get("tag_id")
        if told and isinstance(tag, int) and tag not in told:
            raise self.error(
                f"parameter 'tag_id': the dock this run is told of has no tag {tag}"
                f" (its tags: {', '.join(map(str, told))})"
            )
        self.restart()

    def restart(self) -> None:
        """Judge afresh from the newest frame (a new docking stage), as if the tag had been seen
        before it."""
        self._value: float | None = None
        self._seen = 0  # the last frame index accounted for

    def score(self) -> float:
        """Account for each camera frame since the last one seen: 1.0 with the tag, ``decay`` less
        without (nothing less within blind_range_m of the goal)."""
        feed = self.context.detections
        latest = feed.latest
        if self._value is None:  # a fresh start judges from the newest frame alone
            self._value, self._seen = 1.0, (latest.index - 1 if latest is not None else 0)
        tag, decay = self.get_input("tag_id"), self.get_input("decay")
        to_goal = float(np.linalg.norm(nose_in_dock(self, self.context.localization.estimate())))
        if to_goal < self.get_input("blind_range_m") or to_goal > (
            self.get_input("acquire_range_m") or np.inf
        ):
            decay = 0.0
        for frame in feed.since(self._seen):
            self._value = 1.0 if frame.has(tag) else max(0.0, self._value - decay)
            self._seen = frame.index
        return self._value


@register
class Glideslope(ScoreChecker):
    """1.0 when the nose (on the estimate) is inside the virtual cone in front of the dock (paper
    fig. 3), else 0.0.

    The cone's axis is the told dock axis; its apex ``apex_m`` behind the docking goal, its
    half-angle ``half_angle_deg``; it ends ``max_range_m`` out from the goal.
    """

    SERVICES = ("localization", "dock", "body")
    PORTS = (
        input_port(
            "half_angle_deg",
            Float(min=0.5, max=60.0),
            default=12.0,
            unit="deg",
            description="half-angle of the cone",
        ),
        input_port(
            "apex_m",
            Float(min=0.0),
            default=0.5,
            unit="m",
            description="apex behind the docking goal",
        ),
        input_port(
            "max_range_m",
            Float(min=0.1),
            default=8.0,
            unit="m",
            description="the cone ends this far out",
        ),
        SCORE,
    )

    def score(self) -> float:
        """1.0 if the nose is no further out than max_range_m and within half_angle_deg of the axis,
        seen from the apex."""
        x, y, z = nose_in_dock(self, self.context.localization.estimate())
        depth_along = x + self.get_input("apex_m")
        if depth_along <= 0.0 or x > self.get_input("max_range_m"):
            return 0.0
        return (
            1.0
            if np.arctan2(np.hypot(y, z), depth_along)
            <= np.deg2rad(self.get_input("half_angle_deg"))
            else 0.0
        )


@register
class DockContact(ScoreChecker):
    """1.0 while the dock-contact sample (the end-stop switch, over the dock's link) says closed."""

    SERVICES = ("dock_contact",)
    PORTS = (SCORE,)

    def score(self) -> float:
        """The switch as sampled at the executive's current time: 1.0 closed, 0.0 open."""
        return 1.0 if self.context.dock_contact.closed(self.context.clock.now()) else 0.0


@register
class ProbabilityScore(ScoreChecker):
    """Any score in [0, 1] from the blackboard: the plug-in point for learned detectors."""

    PORTS = (
        input_port(
            "score", Float(min=0.0, max=1.0), description='the score, e.g. "{classifier_p}"'
        ),
    )

    def score(self) -> float:
        """The score input as read this tick; a value outside [0, 1] fails the checker, which
        DockingConditions then counts as 0."""
        return float(
            self.get_input("score")
        )  # its "score" is an input: ScoreChecker's set_output skips it


@register
class DockingConditions(ControlNode):
    """Tick every checker child and combine their scores: SUCCESS at or above the threshold,
    FAILURE below (the reason in docking_error).

    No threshold: every score must be 1.0 (the paper's default). ``mode: sum`` compares the sum
    of the scores with ``threshold``, ``mode: probability`` their mean.  The scores of the last
    tick are in ``docking_conditions`` ("name=score,..."); a failure sets ``docking_state`` to
    ERROR and ``docking_error`` to "score:name=score,...".  Every child counts, two of one
    name too; they then publish one ``score_<name>`` (the later's): name them to read both.
    """

    PUBLISHES = (*STAGE, CONDITIONS)
    PORTS = (
        input_port(
            "threshold",
            Float(min=0.0),
            default=None,
            description="sum or probability needed (default: all scores 1.0)",
        ),
        input_port(
            "mode",
            Choice(("sum", "probability")),
            default="sum",
            description="sum: the scores' sum; probability: their mean",
        ),
    )

    def __init__(self, args: NodeArgs, children: Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self._epoch = -1
        # the last tick's sum of scores and the sum it had to reach, and the ticks so far (a
        # recording plots the sums of the instance that ticked)
        self.last_sum, self.last_required, self.ticks = float("nan"), float("nan"), 0
        for child in cast("list[BtNode]", self.children):  # see ControlNode
            problem = self.child_problem(type(child))
            if problem is not None:
                file, line, column = child.args.where
                raise MissionError(
                    [Diagnostic(file, line, column, f"{child.args.path}: {problem}")]
                )

    @classmethod
    def check_given(cls, given: Collection[str]) -> list[str]:
        """A mode without a threshold does nothing (every score must then be 1.0): a slip."""
        if "mode" in given and "threshold" not in given:
            return [
                "parameter 'mode' combines the scores for 'threshold', which is not given"
                " (without one every score must be 1.0)"
            ]
        return []

    @classmethod
    def check_static(cls, params: Mapping[str, Any], n_children: int) -> list[str]:
        """A threshold the scores (each 0 … 1) could never reach: the conditions would abort
        every docking at its first tick."""
        threshold = params.get("threshold")
        if threshold is None:
            return []
        mode = params.get("mode", "sum")
        reach = 1.0 if mode == "probability" else float(n_children)
        if threshold > reach:
            what = (
                "the mean of the scores"
                if mode == "probability"
                else (f"the sum of {n_children} scores")
            )
            return [f"parameter 'threshold': {threshold} is more than {what} can reach ({reach:g})"]
        return []

    @classmethod
    def child_problem(cls, child: type[BtNode]) -> str | None:
        if issubclass(child, ScoreChecker):
            return None
        return (
            "DockingConditions takes score checkers only "
            "(MarkerVisibility, Glideslope, DockContact, ProbabilityScore, ...)"
        )

    def execute(self) -> Execution:
        """Tick every checker, then judge their scores (see the class docstring); a checker that
        could not score counts 0.  A new docking stage restarts the checkers' history first."""
        # every child is a ScoreChecker: __init__ refused anything else
        checkers = cast("list[ScoreChecker]", self.children)
        # a reactive parent halts this node every tick its action runs, so IDLE says nothing:
        # the checkers' history starts afresh when the docking stage changes (a new attempt)
        epoch = stage_epoch(self)
        if epoch != self._epoch:
            self._epoch = epoch
            for child in checkers:
                child.restart()
        # one score per child, by position: two checkers of one name (two MarkerVisibility
        # of other tags) both count
        scores: list[tuple[str, float]] = []
        for child in checkers:
            yield from child.tick()
            if (
                child.result is not Status.SUCCESS
            ):  # a checker that could not score (a script or entry error)
                child.last_score = 0.0
            scores.append((child.name, child.last_score))
        self.reset_children()
        threshold = self.get_input("threshold")
        total = sum(score for _, score in scores)
        if threshold is None:
            holds = all(score >= 1.0 for _, score in scores)
            required = float(len(scores))
        else:
            by_sum = self.get_input("mode") == "sum"
            combined = total if by_sum else total / len(scores)
            # at the threshold holds: three scores of 0.7 average to 0.6999999999999998
            holds = combined >= threshold or math.isclose(combined, threshold, rel_tol=1e-9)
            required = threshold if by_sum else threshold * len(scores)
        self.last_sum, self.last_required, self.ticks = total, required, self.ticks + 1
        # rounded down: a 0.999 that failed "all must be 1.0" does not read as 1.00
        text = ",".join(
            f"{name}={math.floor(value * 100 + 1e-9) / 100:.2f}" for name, value in scores
        )
        self.scope.set(CONDITIONS, text)
        if holds:
            return Status.SUCCESS
        publish_state(self, DockingState.ERROR, f"score:{text}")
        self.feedback_message = f"score:{text}"
        return Status.FAILURE
