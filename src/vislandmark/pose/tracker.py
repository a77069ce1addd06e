"""The pose through a drive: a small set of pose hypotheses carried with the odometry (§7.2).

A :class:`Tracker` takes one frame's detections at a time (:meth:`Tracker.step`) and keeps
every pose hypothesis the data cannot yet tell apart, each an extended Kalman filter
(:class:`~vislandmark.pose.PoseFilter`) with a log-weight:

1. Between frames each hypothesis is moved by the odometry's increment (or, without odometry,
   its covariance grows with time).
2. Each hypothesis associates the frame jointly (:func:`~vislandmark.pose.association.
   joint_hypotheses`). Its best association updates it; an association nearly as likely that
   pairs the frame otherwise splits it in two. The weights add the associations' scores, so a
   hypothesis that sees marks where the map has none, or misses marks it should see, loses
   weight frame by frame. Hypotheses that end at one pose merge; unlikely ones are dropped.
3. Without a hypothesis (no prior yet, or lost), the frame's triples and elevation pairs
   propose poses (:mod:`~vislandmark.pose.hypotheses`), each verified against the whole frame;
   a hypothesis born so waits ``confirm_frames`` frames before its pose is claimed, and the
   odometry's motion carries the poses a frame leaves open until the data tells them apart.
4. A pose is claimed when one hypothesis holds ``confidence`` of the weight: the record's
   ``state`` is ``"tracking"``. With several and none dominant it is ``"ambiguous"``: no pose is
   claimed and the hypotheses are listed. ``"starting"`` before any hypothesis is confirmed;
   ``"lost"`` when the claimed hypothesis has failed to explain the marks seen for
   ``lost_frames`` frames (new proposals are then sought every frame).

The odometry's errors are learnt by every filter: its heading drift (radians per metre, prior
:data:`BIAS_STD`) and its distance scale (prior :data:`SCALE_STD`) are states of the filter.
The motion noise adapts to the innovations: a factor on the filter's ``slip``, ``turn_slip`` and
``drift`` follows the average normalised innovation (expected 1) within :data:`ADAPT_RANGE`.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import check_int, check_number, check_type
from .association import AssociationModel, joint_hypotheses, unpaired_reasons
from .camera import Camera
from .filter import PoseFilter
from .geometry import Pose, wrap_angle
from .hypotheses import MAX_PROPOSALS, TooAmbiguous, propose, refine, verify
from .index import MarkIndex
from .marks import Mark, MarkMap
from .motion import BIAS_STD, BIAS_WALK, DRIFT, SCALE_STD, SLIP, TURN_SLIP, OdometryTrack
from .records import TrackRecord, why_no_start
from .sightings import Sightings

STILL_NOISE = (0.5, 0.5, 0.2)
"""Without odometry: the random walk of a vehicle that may move, in x, y (m / sqrt(s)) and
heading (rad / sqrt(s))."""

ADAPT_RANGE = (1.0, 400.0)
"""Bounds of the motion-noise factor (on the variances)."""

ADAPT_RATE = 0.15
"""How fast the factor follows the average normalised innovation, per frame with a pairing."""

PRUNE = math.log(1e5)
"""Hypotheses whose weight falls this far below the best are dropped."""

SPLIT = math.log(1e3)
"""An association within this of a hypothesis's best splits it."""

MAX_SPLIT = 4
"""Most children one hypothesis splits into in a frame."""

MERGE = 1.0
"""Two hypotheses whose poses differ by a squared Mahalanobis distance under this merge."""

MIN_TRAVEL = (0.02, math.radians(0.5))
"""Distance (metres) or turn (radians) the vehicle must have made since the last frame used
for a frame's sightings to update the hypotheses and their weights."""

ITERATE_STD = (0.25, math.radians(5.0))
"""Beyond this position (metres, root of the trace) or heading (radians) uncertainty, a
hypothesis's update is relinearised; within, one step of the association's information."""

RELOCALISE = math.log(1e2)
"""Weight below the best at which proposals made while tracking are born."""


class _Hypothesis:
    """One pose hypothesis: its filter, log-weight, birth frame and motion-noise factor."""

    __slots__ = ("filter", "weight", "born", "factor", "nis", "pairs", "confirmed")

    def __init__(self, filt: PoseFilter, weight: float, born: int, confirmed: bool) -> None:
        self.filter = filt
        self.weight = weight
        self.born = born
        self.factor = ADAPT_RANGE[0]
        self.nis = 1.0
        self.pairs: tuple = ()
        self.confirmed = confirmed

    def child(self, weight: float) -> _Hypothesis:
        twin = _Hypothesis(self.filter.copy(), weight, self.born, self.confirmed)
        twin.factor, twin.nis = self.factor, self.nis
        return twin


class Tracker:
    """Pose hypotheses through a drive, one frame at a time.

    Parameters
    ----------
    mark_map : MarkMap
    camera : Camera
        Bearings, elevations (with its ``mount_height``), field of view.
    odometry : optional
        Odometry poses in time (:class:`~vislandmark.sources.bags.Odometry`, or any object
        with ``stamp``, ``x``, ``y``, ``heading`` arrays); None: the pose may wander by
        :data:`STILL_NOISE` between frames.
    prior : Pose, optional
        The start pose and its covariance; without it, the tracker starts from the data.
    model : AssociationModel, optional
        Bearing and elevation noise, gate, ranges, detection and false-detection rates.
    recognized : iterable of str, optional
        The targets the recognizer looks for; default the map's. Every target on the map
        must be among them.
    slip, turn_slip, drift : float
        Base motion noise of each filter (:class:`~vislandmark.pose.PoseFilter`).
    bias_std, bias_walk, scale_std : float
        The odometry's heading drift and scale, learnt by the filters (0 leaves one out).
    adaptive : bool
        Scale the motion noise by the innovations.
    confidence : float
        The probability one hypothesis must hold for its pose to be claimed, in (0.5, 1).
    max_hypotheses : int
        Most hypotheses carried.
    confirm_frames : int
        Frames a hypothesis born from the data waits before its pose is claimed.
    lost_frames : int
        Frames of unexplained marks after which the tracker is lost and seeks proposals.
    """

    def __init__(
        self,
        mark_map: MarkMap,
        camera: Camera,
        *,
        odometry=None,
        prior: Pose | None = None,
        model: AssociationModel | None = None,
        recognized=None,
        slip: float = SLIP,
        turn_slip: float = TURN_SLIP,
        drift: float = DRIFT,
        bias_std: float = BIAS_STD,
        bias_walk: float = BIAS_WALK,
        scale_std: float = SCALE_STD,
        adaptive: bool = True,
        confidence: float = 0.99,
        max_hypotheses: int = 24,
        confirm_frames: int = 3,
        lost_frames: int = 5,
    ) -> None:
        check_type(mark_map, "mark_map", MarkMap)
        self.camera = check_type(camera, "camera", Camera)
        check_type(prior, "prior", Pose, optional=True)
        self.model = (
            AssociationModel() if model is None else check_type(model, "model", AssociationModel)
        )
        self.index = MarkIndex(mark_map)
        names = self.index.targets if recognized is None else tuple(recognized)
        missing = sorted(set(self.index.targets) - set(names))
        if missing:
            raise ValueError(
                f"the map's marks use target {missing[0]!r}, which is not recognised (known "
                f"targets: {', '.join(sorted(names)) or 'none'})"
            )
        self.recognized = frozenset(names)
        self.motion = None if odometry is None else OdometryTrack(odometry)
        self.base_noise = np.array(
            [
                check_number(slip, "slip", low=0.0),
                check_number(turn_slip, "turn_slip", low=0.0),
                check_number(drift, "drift", low=0.0),
            ]
        )
        with_odometry = self.motion is not None
        self._filter_args = dict(
            slip=slip,
            turn_slip=turn_slip,
            drift=drift,
            gate=self.model.gate,
            bias_std=check_number(bias_std, "bias_std", low=0.0) if with_odometry else 0.0,
            bias_walk=check_number(bias_walk, "bias_walk", low=0.0),
            scale_std=check_number(scale_std, "scale_std", low=0.0) if with_odometry else 0.0,
        )
        self.adaptive = bool(adaptive)
        self.confidence = check_number(confidence, "confidence", low=0.5, high=1.0 - 1e-9)
        self.max_hypotheses = check_int(max_hypotheses, "max_hypotheses", low=1)
        self.confirm_frames = check_int(confirm_frames, "confirm_frames", low=0)
        self.lost_frames = check_int(lost_frames, "lost_frames", low=1)
        self.prior = prior
        self._hyps: list[_Hypothesis] = []
        self._last_stamp: float | None = None
        self._claimed = False
        self._unexplained = 0
        self._overflow = False
        self._complete = prior is not None
        self._fused_once = False
        self._travel = np.zeros(2)
        self._frame = 0
        self.state = "starting"

    @property
    def hypotheses(self) -> tuple[Pose, ...]:
        """The hypotheses' poses, most probable first."""
        return tuple(h.filter.pose for h in self._hyps)

    def step(
        self, detections, stamp: float, *, frame: int | None = None, camera: Camera | None = None
    ) -> TrackRecord:
        """Take one frame's detections: predict, associate, update, and say what is known.

        Parameters
        ----------
        detections : sequence
            Objects with ``.target`` and ``.center`` (u, v pixels), and optionally ``.extent``
            or ``.box`` (the recognizer's detections).
        stamp : float
            The frame's time, seconds; not earlier than the previous frame's.
        frame : int, keyword only
            The frame's index for the record; default the count of frames stepped.
        camera : Camera, keyword only
            This frame's camera (the tracker's, rescaled to another resolution); default the
            tracker's.

        Returns
        -------
        TrackRecord
        """
        stamp = check_number(stamp, "stamp")
        camera = self.camera if camera is None else check_type(camera, "camera", Camera)
        index = self._frame if frame is None else check_int(frame, "frame", low=0)
        detections = tuple(detections)
        sightings = Sightings.from_detections(detections, camera)
        increment = self._move(stamp)
        if not self._hyps and self.prior is not None and self._frame == 0:
            self._hyps = [_Hypothesis(self._new_filter(self.prior), 0.0, index, True)]
        fuse = self._moved(increment)
        results = self._associate(sightings, camera, fuse)
        if not fuse:
            pass
        elif self.state == "lost" or not self._complete or not any(h.confirmed for h in self._hyps):
            self._seek(sightings, camera, index)
        elif self._unexplained_in(sightings):
            best = self._hyps[0]
            assoc = results.get(id(best), (None, None))[1]
            self._seek(sightings, camera, index, assoc.score if assoc is not None else -math.inf)
        if self._overflow:
            self._overflow = False
            self._hyps = []
            self.state = "starting"
            reason = (
                f"more than {self.max_hypotheses} poses fit; waiting for marks that tell them apart"
            )
            bearings = tuple(float(b) for b in sightings.bearing)
            record = TrackRecord.without_pose(
                index, stamp, self.state, "none", (), (), detections, bearings, reason
            )
            self._frame += 1
            return record
        record = self._record(index, stamp, detections, sightings, camera, results)
        self._frame += 1
        return record

    def _new_filter(self, pose: Pose) -> PoseFilter:
        return PoseFilter(pose, **self._filter_args)

    def _move(self, stamp: float):
        """Predict every hypothesis to ``stamp``: the odometry's increment, or still noise."""
        last, self._last_stamp = self._last_stamp, stamp
        if last is None:
            return (0.0, 0.0)
        if stamp < last:
            raise ValueError(f"The parameter `stamp` must not go back in time: {stamp} < {last}")
        if self.motion is not None:
            d, dturn = self.motion.between(last, stamp)
            for h in self._hyps:
                h.filter.predict(d, dturn)
            return (d, dturn)
        extra = np.diag(np.square(STILL_NOISE)) * (stamp - last)
        for h in self._hyps:
            h.filter.inflate(extra)
        return None

    def _moved(self, increment) -> bool:
        """Whether the vehicle has moved enough since the last frame used (or the odometry
        cannot tell) for this frame to bring new information: a still camera sees the same
        errors again (the same pixels, the same light), which are not independent noise."""
        if increment is None or not self._fused_once:
            self._fused_once = True
            self._travel = np.zeros(2)
            return True
        self._travel += np.abs(increment)
        if self._travel[0] < MIN_TRAVEL[0] and self._travel[1] < MIN_TRAVEL[1]:
            return False
        self._travel = np.zeros(2)
        return True

    def _associate(self, sightings, camera, fuse: bool = True) -> dict:
        """Associate every hypothesis and, with ``fuse``, update it; split, merge and prune.
        The results of the surviving hypotheses' associations, by id."""
        children: list[_Hypothesis] = []
        results: dict[int, tuple] = {}
        if not self._hyps:
            return {}
        means = np.array([h.filter.mean for h in self._hyps])
        covs = np.array([h.filter.pose_covariance for h in self._hyps])
        found = joint_hypotheses(
            sightings, self.index, means, covs, camera, self.model, self.recognized
        )
        if not fuse:
            for h, result in zip(self._hyps, found):
                h.pairs = result.best.pairs
            return {id(h): (result, result.best) for h, result in zip(self._hyps, found)}
        for h, result in zip(list(self._hyps), found):
            best = result.best.score
            options = [a for a in result.hypotheses if a.score >= best - SPLIT][:MAX_SPLIT]
            kids = [h] + [h.child(h.weight) for _ in options[1:]]
            for kid, assoc in zip(kids, options):
                kid.weight += assoc.score
                self._update(kid, assoc, sightings, camera)
                children.append(kid)
                results[id(kid)] = (result, assoc)
        if not children:
            return {}
        self._hyps = self._prune(children)
        return {id(h): results[id(h)] for h in self._hyps if id(h) in results}

    def _update(self, h: _Hypothesis, assoc, sightings, camera) -> None:
        """Update one hypothesis with its association's pairs: one step from the information
        the search summed, or, from a wide estimate, the iterated step."""
        h.pairs = assoc.pairs
        if not assoc.pairs:
            return
        f = h.filter
        p = f.pose_covariance
        tight = p[0, 0] + p[1, 1] < ITERATE_STD[0] ** 2 and p[2, 2] < ITERATE_STD[1] ** 2
        if tight and assoc.info:
            f.update_information(assoc.info)
        else:
            dets = [d for d, _ in assoc.pairs]
            marks = np.array([m for _, m in assoc.pairs])
            ix = self.index
            f.update_many(
                sightings.bearing[dets],
                ix.xy[marks],
                self.model.sigma,
                elevations=sightings.elevation[dets],
                heights=ix.z[marks],
                camera_height=camera.mount_height,
                sigma_elevation=self.model.sigma_elevation,
                marks_cov=ix.cov[marks],
                height_std=ix.z_std[marks],
                gated=False,
            )
        if self.adaptive:
            h.nis = 0.7 * h.nis + 0.3 * assoc.d2 / max(assoc.dof, 1)
            h.factor *= math.exp(ADAPT_RATE * math.log(max(h.nis, 1e-3)))
            h.factor = min(max(h.factor, ADAPT_RANGE[0]), ADAPT_RANGE[1])
            f = h.filter
            f.slip, f.turn_slip, f.drift = (self.base_noise * math.sqrt(h.factor)).tolist()

    def _prune(self, hyps: list[_Hypothesis]) -> list[_Hypothesis]:
        """Normalise the weights, merge hypotheses at one pose, drop the unlikely ones."""
        hyps.sort(key=lambda h: -h.weight)
        top = hyps[0].weight
        hyps = [h for h in hyps if h.weight >= top - PRUNE]
        means = np.array([h.filter.mean for h in hyps])
        covs = np.array([h.filter.pose_covariance for h in hyps])
        kept: list[int] = []
        for j, h in enumerate(hyps):
            twin = _twin(means, covs, kept, j)
            if twin is not None:
                k = hyps[twin]
                k.weight = float(np.logaddexp(k.weight, h.weight))
                k.confirmed = k.confirmed or h.confirmed
                k.born = min(k.born, h.born)
                continue
            if len(kept) == self.max_hypotheses:
                self._overflow = True
                break
            kept.append(j)
        out = [hyps[j] for j in kept]
        total = float(np.logaddexp.reduce([h.weight for h in out]))
        for h in out:
            h.weight -= total
        return out

    def _seek(self, sightings, camera, index: int, explained: float | None = None) -> None:
        """Propose poses from the frame (and the marks followed), verify them, and add the
        births to the hypotheses.

        The hypotheses must never lack a pose the frame allows, or the likeliest of the rest
        would be claimed. A seek is incomplete when the frame allows more poses than can be
        followed, or when one of its associations of two pairings only, less one of them (that
        detection false; one mark does not fix a pose), is within ``log(1 / (1 -
        confidence))`` of the best (what a claim may leave out): no pose is then claimed
        until a seek is complete. While a confirmed hypothesis explains the frame
        (``explained``, its association's score) within that of the best proposal,
        a seek made for a detection it leaves unpaired does not make the hypotheses
        incomplete.
        """
        on_map = sum(self.index.target_code(t) >= 0 for t in sightings.targets)
        if on_map < 2:
            return
        proposals = propose(sightings, self.index, camera, self.model)
        try:
            if len(proposals) > MAX_PROPOSALS:
                raise TooAmbiguous(f"more than {MAX_PROPOSALS} proposals")
            found = verify(
                proposals,
                sightings,
                self.index,
                camera,
                self.model,
                self.recognized,
                limit=self.max_hypotheses,
            )
        except TooAmbiguous:
            self._complete = explained is not None and self._complete
            return
        if not found:
            return
        top = found[0].score
        margin = -math.log1p(-self.confidence)
        if explained is not None and explained >= top - margin:
            return
        base = self._hyps[0].weight - RELOCALISE if explained is not None else 0.0
        births, complete = [], True
        for v in found:
            if v.score < top - margin:
                break
            if len(v.pairs) <= 2 and v.score - v.weakest >= top - margin:
                complete = False
            pose = refine(v.pose, v.pairs, sightings, self.index, camera, self.model)
            if pose is not None:
                h = _Hypothesis(self._new_filter(pose), base + v.score - top, index, False)
                h.pairs = v.pairs
                births.append(h)
        if len(births) > self.max_hypotheses:
            births, complete = [], False
        self._complete = complete
        if births:
            self._hyps = self._prune(self._hyps + births)

    def _record(self, index, stamp, detections, sightings, camera, results) -> TrackRecord:
        """Decide what is claimed and say why for every detection."""
        n = len(detections)
        bearings = tuple(float(b) for b in sightings.bearing)
        probs = tuple(math.exp(h.weight) for h in self._hyps)
        poses = tuple(h.filter.pose for h in self._hyps)
        if not self._hyps:
            self.state = "lost" if self.state == "lost" else "starting"
            why = why_no_start(sightings, self.index)
            return TrackRecord.without_pose(
                index, stamp, self.state, "none", (), (), detections, bearings, why
            )
        best = self._hyps[0]
        result, assoc = results.get(id(best), (None, None))
        if result is None:
            f = best.filter
            (result,) = joint_hypotheses(
                sightings,
                self.index,
                f.mean,
                f.pose_covariance,
                camera,
                self.model,
                self.recognized,
                slack=0,
                keep=1,
            )
            assoc = result.best
        if not best.confirmed and index - best.born >= self.confirm_frames:
            best.confirmed = True
        self._watch(best, sightings)
        claim = (
            probs[0] >= self.confidence
            and best.confirmed
            and self._complete
            and self.state != "lost"
        )
        marks: list[Mark | None] = [None] * n
        if result is not None and assoc is not None:
            reasons = unpaired_reasons(assoc, result, sightings, self.index)
            for d, m in assoc.pairs:
                marks[d] = self.index.marks[m]
        else:
            reasons = [""] * n
        if claim:
            method = "update" if assoc is not None and assoc.pairs else "predict"
            if not self._claimed:
                method = "start"
            self._claimed = True
            self.state = "tracking"
            return TrackRecord(
                index,
                stamp,
                self.state,
                method,
                best.filter.pose,
                poses,
                probs,
                detections,
                bearings,
                tuple(marks),
                tuple(reasons),
            )
        self._claimed = False
        if self.state != "lost":
            self.state = "ambiguous" if len(self._hyps) > 1 else "starting"
        why = {
            "lost": "lost: the marks seen do not fit the pose; seeking the pose again",
            "ambiguous": f"ambiguous: {len(self._hyps)} poses fit",
            "starting": "the pose is not yet confirmed",
        }[self.state]
        method = "ambiguous" if self.state == "ambiguous" else "none"
        return TrackRecord.without_pose(
            index, stamp, self.state, method, poses, probs, detections, bearings, why
        )

    def _unexplained_in(self, sightings) -> bool:
        """Whether the best hypothesis leaves a detection of a mapped target unexplained in a
        frame of two or more such detections: another pose may explain it, so proposals are
        sought."""
        on_map, free, _ = self._left_unpaired(self._hyps[0], sightings)
        return len(on_map) >= 2 and bool(free)

    def _watch(self, best: _Hypothesis, sightings) -> None:
        """Count the frames whose on-map detections the best hypothesis cannot explain."""
        _, free, paired = self._left_unpaired(best, sightings)
        if len(free) >= 2 and len(paired) < len(free):
            self._unexplained += 1
        elif paired:
            self._unexplained = 0
            if self.state == "lost":
                self.state = "ambiguous"
        if self._unexplained >= self.lost_frames and best.confirmed:
            self.state = "lost"

    def _left_unpaired(self, h: _Hypothesis, sightings) -> tuple[list[int], list[int], set[int]]:
        """The frame's detections of mapped targets, those of them hypothesis ``h`` leaves
        unpaired (and not one object with a paired one), and those it pairs."""
        on_map = [i for i, t in enumerate(sightings.targets) if self.index.target_code(t) >= 0]
        paired = {d for d, _ in h.pairs}
        free = [
            i
            for i in on_map
            if i not in paired and not any(sightings.conflicts[i, d] for d in paired)
        ]
        return on_map, free, paired


def _twin(means, covs, kept: list[int], j: int) -> int | None:
    """The first of the ``kept`` hypotheses at the pose of hypothesis ``j``: the squared
    Mahalanobis distance of their means, with their covariances summed, under :data:`MERGE`."""
    if not kept:
        return None
    d = means[kept] - means[j]
    d[:, 2] = wrap_angle(d[:, 2])
    s = covs[kept] + covs[j]
    d2 = np.einsum("ki,ki->k", d, np.linalg.solve(s, d[:, :, None])[:, :, 0])
    close = np.flatnonzero(d2 < MERGE)
    return kept[int(close[0])] if len(close) else None
