"""The pose through a drive: a small set of pose hypotheses carried with the odometry (§7.2).

A :class:`Tracker` takes one frame's detections at a time (:meth:`Tracker.step`) and keeps
every pose hypothesis the data cannot yet tell apart, each an extended Kalman filter
(:class:`~vislandmark.tracking.PoseFilter`) with a log-weight:

1. Between frames each hypothesis is moved by the odometry's increment (or, without odometry,
   its covariance grows with time).
2. Each hypothesis associates the frame jointly (:func:`~vislandmark.tracking.association.
   joint_associations`). Its best association updates it; an association nearly as likely that
   pairs the frame otherwise splits it in two. The weights add the associations' scores, so a
   hypothesis that sees marks where the map has none, or misses marks it should see, loses
   weight frame by frame; a detection it leaves unpaired at the place of a mark of another
   target may be that mark read as another card (:func:`~vislandmark.tracking.association.
   cross_find_gains`), and since the recognizer's errors persist while the view does, a frame
   adds its scores in the share of :data:`DECORRELATE` the vehicle has moved. Hypotheses that
   end at one pose merge; unlikely ones are dropped.
3. Without a hypothesis (no prior yet, or lost), the frame's triples and elevation pairs
   propose poses (:mod:`~vislandmark.tracking.proposals`), each verified against the whole frame;
   a hypothesis born so waits ``confirm_frames`` frames before its pose is claimed, and the
   odometry's motion carries the poses a frame leaves open until the data tells them apart.
4. A pose is claimed when one hypothesis holds ``confidence`` of the weight: the record's
   ``state`` is ``"tracking"``. With several and none dominant it is ``"ambiguous"``: no pose is
   claimed and the hypotheses are listed. ``"starting"`` before any hypothesis is confirmed;
   ``"lost"`` when the claimed hypothesis has failed to explain the marks seen for
   ``lost_frames`` frames (new proposals are then sought every frame).

The odometry's errors are learnt by every filter: its heading drift and its distance scale
(priors in :class:`~vislandmark.tracking.motion.MotionNoise`) are states of the filter. The
motion noise adapts to the innovations: a factor on the random walk's standard deviations,
one a hypothesis, follows the average normalised innovation (expected 1) within
:data:`ADAPT_RANGE` and is passed to each prediction. The states and their one transition
function are in :mod:`~vislandmark.tracking.states`, the hypotheses in
:mod:`~vislandmark.tracking.hypothesis_set`, the records in
:mod:`~vislandmark.tracking.records`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .._validate import check_int, check_number, check_type
from ..pose.camera import Camera
from ..pose.geometry import Pose
from ..pose.index import MarkIndex
from ..pose.marks import MarkMap
from .association import AssociationModel, cross_find_gains, joint_associations
from .filter import PoseFilter
from .hypothesis_set import PRUNE, HypothesisSet, PoseHypothesis
from .integrity import DEFAULT_RISK, claim_radius
from .motion import MotionNoise, OdometryTrack, wander_covariance
from .proposals import MAX_PROPOSALS, TooAmbiguous, propose, refine, screen, verify
from .records import claimed_record, unclaimed_reason, unclaimed_record, why_no_start
from .search import CLUSTER, PoseSearch
from .sightings import Sightings, checked_sizes, paired_measurements
from .states import Evidence, Reason, State, Why, next_state

ADAPT_RANGE = (1.0, 400.0)
"""Bounds of the motion-noise factor (on the variances)."""

ADAPT_RATE = 0.15
"""How fast the factor follows the average normalised innovation, per frame with a pairing."""

NIS_MEMORY = 0.7
"""The share of a hypothesis's average normalised innovation kept from frame to frame."""

MIN_TRAVEL = (0.02, math.radians(0.5))
"""Distance (metres) or turn (radians) the vehicle must have made since the last frame used
for a frame's sightings to update the hypotheses and their weights."""

ITERATE_STD = (0.25, math.radians(5.0))
"""Beyond this position (metres, root of the trace) or heading (radians) uncertainty, a
hypothesis's update is relinearised; within, one step of the association's information."""

LISTED = 10
"""Most poses of the global search a record lists by default (its count says how many
fit)."""

DECORRELATE = (0.05, 0.1)
"""Travel (metres) or turn (radians) after which a frame's evidence between the hypotheses is
independent of the last frame's. The recognizer's misses and false finds persist while the
view stays nearly the same, so the weights take of a frame's scores the share of this the
vehicle has moved since the last frame used (at most all): a false find seen again is not
new evidence against the pose it does not fit."""

RELOCALISE = math.log(1e2)
"""Weight below the best at which proposals made while tracking are born."""


class Tracker:
    """Pose hypotheses through a drive, one frame at a time.

    Parameters
    ----------
    mark_map : MarkMap
    camera : Camera
        Bearings, elevations (with its ``mount_height``), field of view.
    odometry : optional
        Odometry poses in time (:class:`~vislandmark.tracking.Odometry`, or any object
        with ``stamp``, ``x``, ``y``, ``heading`` arrays); None: the pose may wander by
        :data:`~vislandmark.tracking.motion.WANDER` between frames.
    prior : Pose, optional
        The start pose and its covariance; without it, the tracker starts from the data.
    model : AssociationModel, optional
        Bearing and elevation noise, gate, ranges, detection and false-detection rates.
    recognized : iterable of str, optional
        The targets the recognizer looks for; default the map's. Every target on the map
        must be among them.
    noise : MotionNoise, optional
        The odometry's errors, the base of every filter's motion noise; the drift and scale
        are learnt only with odometry. Default :class:`~vislandmark.tracking.MotionNoise`'s.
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
    integrity_risk : float
        The chance allowed that the true position lies beyond a claim's protection radius
        (:attr:`TrackRecord.protection_m`), in (0, 0.5].
    listed : int
        Most poses of the global search an ambiguous record lists (its ``count`` says how
        many fit).
    sizes : mapping, optional
        Target name -> (width, height), metres (:func:`~vislandmark.tracking.sightings.
        target_sizes`): the detections of these targets measure their range from their
        apparent size (:attr:`Sightings.range`), one more row of every pose's fit, gate and
        proposal. Detections that carry ``range_m`` and ``range_sigma_m`` give theirs.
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
        noise: MotionNoise | None = None,
        adaptive: bool = True,
        confidence: float = 0.99,
        max_hypotheses: int = 24,
        confirm_frames: int = 3,
        lost_frames: int = 5,
        integrity_risk: float = DEFAULT_RISK,
        listed: int = LISTED,
        sizes=None,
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
        noise = MotionNoise() if noise is None else check_type(noise, "noise", MotionNoise)
        self.noise = noise if self.motion is not None else noise.fixed()
        self.adaptive = bool(adaptive)
        self.confidence = check_number(confidence, "confidence", low=0.5, high=1.0 - 1e-9)
        self.hypotheses_set = HypothesisSet(check_int(max_hypotheses, "max_hypotheses", low=1))
        self.search = PoseSearch()
        self.confirm_frames = check_int(confirm_frames, "confirm_frames", low=0)
        self.lost_frames = check_int(lost_frames, "lost_frames", low=1)
        self.listed = check_int(listed, "listed", low=1)
        self.integrity_risk = check_number(integrity_risk, "integrity_risk", low=1e-12, high=0.5)
        self.sizes = None if sizes is None else checked_sizes(sizes)
        self.prior = prior
        self._last_stamp: float | None = None
        self._claimed = False
        self._unexplained = 0
        self._complete = prior is not None
        self._fused_once = False
        self._travel = np.zeros(2)
        self._frame = 0
        self.state = State.STARTING

    @property
    def max_hypotheses(self) -> int:
        """Most hypotheses carried."""
        return self.hypotheses_set.limit

    @property
    def hypotheses(self) -> tuple[Pose, ...]:
        """The hypotheses' poses, most probable first."""
        return tuple(h.filter.pose for h in self.hypotheses_set)

    def step(
        self, detections, stamp: float, *, frame: int | None = None, camera: Camera | None = None
    ):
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
        sightings = Sightings.from_detections(detections, camera, sizes=self.sizes)
        moved = self._predict(stamp)
        hyps = self.hypotheses_set
        if not hyps and self.prior is not None and self._frame == 0:
            hyps.items = [self._hypothesis(self.prior, 0.0, index, True)]
        share = self._new_share(moved)
        results, overflow = self._associate(sightings, camera, share)
        if share and not overflow:
            overflow = self._seek_if_needed(sightings, camera, index, results)
        self._frame += 1
        if overflow:
            hyps.clear()
            self.state = next_state(self.state, Evidence(0, overflow=True))
            why = Reason(
                Why.TOO_MANY_POSES,
                f"more than {self.max_hypotheses} poses fit; waiting for marks that tell them "
                "apart",
            )
            return unclaimed_record(index, stamp, self.state, detections, sightings, (), (), why)
        return self._record(index, stamp, detections, sightings, camera, results)

    def _hypothesis(self, pose: Pose, weight: float, born: int, confirmed: bool):
        filt = PoseFilter(pose, noise=self.noise, gate=self.model.gate)
        return PoseHypothesis(filt, weight, born, confirmed, ADAPT_RANGE[0])

    def _noise_of(self, h: PoseHypothesis) -> MotionNoise:
        """The motion noise of hypothesis ``h``: the base scaled by its factor."""
        return self.noise.scaled(math.sqrt(h.factor)) if self.adaptive else self.noise

    def _predict(self, stamp: float) -> tuple[float, float] | None:
        """Move every hypothesis to ``stamp``: by the odometry's increment, which is returned
        (metres, radians), or without odometry by the wander; None when no increment is
        known (the first frame, or no odometry)."""
        last, self._last_stamp = self._last_stamp, stamp
        if last is None:
            return None
        if stamp < last:
            raise ValueError(f"The parameter `stamp` must not go back in time: {stamp} < {last}")
        if self.motion is None:
            extra = wander_covariance(stamp - last)
            for h in self.hypotheses_set:
                h.filter.inflate(extra)
            return None
        d, dturn = self.motion.between(last, stamp)
        for h in self.hypotheses_set:
            h.filter.predict(d, dturn, self._noise_of(h))
        self.search.move(d, dturn)
        return (d, dturn)

    def _new_share(self, increment) -> float:
        """The share of this frame's evidence that is new: 0 when the vehicle has not moved
        :data:`MIN_TRAVEL` since the last frame used (a still camera sees the same errors
        again: the same pixels, the same light, which are not independent noise), else its
        travel since then against :data:`DECORRELATE`, at most 1 (1 when the odometry cannot
        tell)."""
        if increment is None or not self._fused_once:
            self._fused_once = True
            self._travel = np.zeros(2)
            return 1.0
        self._travel += np.abs(increment)
        if self._travel[0] < MIN_TRAVEL[0] and self._travel[1] < MIN_TRAVEL[1]:
            return 0.0
        share = float(min(1.0, np.max(self._travel / DECORRELATE)))
        self._travel = np.zeros(2)
        return share

    def _associate(self, sightings, camera, share: float) -> tuple[dict, bool]:
        """Associate every hypothesis and, with a ``share`` of new evidence (0: none), update
        it and add that share of its association's score to its weight; split, merge and prune.
        The results of the surviving hypotheses' associations, by id, and whether the
        hypotheses overflowed."""
        hyps = self.hypotheses_set
        if not hyps:
            return {}, False
        found = joint_associations(
            sightings,
            self.index,
            hyps.means,
            hyps.covariances,
            camera,
            self.model,
            self.recognized,
        )
        if not share:
            for h, result in zip(hyps, found):
                h.pairs = result.best.pairs
            return {id(h): (result, result.best) for h, result in zip(hyps, found)}, False
        children, results = [], {}
        for h, result in zip(list(hyps), found):
            for kid, assoc in hyps.split(h, self._with_cross_finds(h, result, sightings, camera)):
                kid.weight += share * assoc.score
                self._update(kid, assoc, sightings, camera)
                children.append(kid)
                results[id(kid)] = (result, assoc)
        if not children:
            return {}, False
        overflow = hyps.prune(children)
        return {id(h): results[id(h)] for h in hyps if id(h) in results}, overflow

    def _with_cross_finds(self, h: PoseHypothesis, result, sightings, camera) -> list:
        """The associations of ``h``, each scored with its unpaired detections' chance of
        being finds on another mapped mark (:func:`~vislandmark.tracking.association.
        cross_find_gains`), best first."""
        f = h.filter
        gains = cross_find_gains(
            sightings, self.index, f.mean, f.pose_covariance, camera, self.model
        )
        total = float(gains.sum())
        scored = [
            replace(a, score=a.score + total - sum(gains[d] for d, _ in a.pairs))
            for a in result.associations
        ]
        return sorted(scored, key=lambda a: -a.score)

    def _update(self, h: PoseHypothesis, assoc, sightings, camera) -> None:
        """Update one hypothesis with its association's pairs: one step from the information
        the search summed, or, from a wide estimate, the iterated step."""
        h.pairs = assoc.pairs
        if not assoc.pairs:
            return
        f = h.filter
        p = f.pose_covariance
        tight = p[0, 0] + p[1, 1] < ITERATE_STD[0] ** 2 and p[2, 2] < ITERATE_STD[1] ** 2
        measured = paired_measurements(assoc.pairs, sightings, self.index, camera, self.model)
        if tight and assoc.info:
            f.update_information(assoc.info, f.sighting_rows(**measured))
        else:
            f.update_many(**measured)
        if self.adaptive:
            h.nis = NIS_MEMORY * h.nis + (1.0 - NIS_MEMORY) * assoc.d2 / max(assoc.dof, 1)
            h.factor *= math.exp(ADAPT_RATE * math.log(max(h.nis, 1e-3)))
            h.factor = min(max(h.factor, ADAPT_RANGE[0]), ADAPT_RANGE[1])

    def _seek_if_needed(self, sightings, camera, index: int, results: dict) -> bool:
        """Seek proposals when there is no confirmed hypothesis, the tracker is lost or the
        hypotheses are incomplete, or the best leaves a detection unexplained; whether the
        hypotheses overflowed."""
        hyps = self.hypotheses_set
        if self.state is State.LOST or not self._complete or not any(h.confirmed for h in hyps):
            return self._seek(sightings, camera, index)
        if self._unexplained_in(sightings):
            assoc = results.get(id(hyps.best), (None, None))[1]
            return self._seek(
                sightings, camera, index, assoc.score if assoc is not None else -math.inf
            )
        return False

    def _seek(self, sightings, camera, index: int, explained: float | None = None) -> bool:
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
        searching = explained is None and len(self.search) > 0
        if on_map < 2 and not searching:
            return False
        proposals = (
            propose(sightings, self.index, camera, self.model) if on_map >= 2 else np.zeros((0, 3))
        )
        if searching:
            return self._search_step(sightings, camera, index, proposals)
        try:
            if len(proposals) > MAX_PROPOSALS:
                raise TooAmbiguous(f"more than {MAX_PROPOSALS} proposals")
            found = self._verify(proposals, sightings, camera)
        except TooAmbiguous:
            if explained is None:
                return self._search_step(sightings, camera, index, proposals)
            return False
        if not found:
            return False
        top = found[0].score
        margin = -math.log1p(-self.confidence)
        if explained is not None and explained >= top - margin:
            return False
        hyps = self.hypotheses_set
        base = hyps.best.weight - RELOCALISE if explained is not None else 0.0
        births, complete = [], True
        for v in found:
            if v.score < top - margin:
                break
            if len(v.pairs) <= 2 and v.score - v.weakest >= top - margin:
                complete = False
            pose = refine(v.pose, v.pairs, sightings, self.index, camera, self.model)
            if pose is not None:
                h = self._hypothesis(pose, base + v.score - top, index, False)
                h.pairs = v.pairs
                births.append(h)
        if len(births) > self.max_hypotheses:
            if explained is None:
                return self._search_step(sightings, camera, index, proposals)
            births, complete = [], False
        self._complete = complete
        return hyps.prune(hyps.items + births) if births else False

    def _verify(self, proposals, sightings, camera):
        """The proposals the frame supports (:func:`~vislandmark.tracking.proposals.verify`),
        at most as many as the hypotheses carried."""
        return verify(
            proposals,
            sightings,
            self.index,
            camera,
            self.model,
            self.recognized,
            limit=self.max_hypotheses,
        )

    def _search_step(self, sightings, camera, index: int, proposals) -> bool:
        """Carry the frame's proposals as coarse candidates (:class:`~vislandmark.tracking.
        search.PoseSearch`) and, once the poses they leave are few enough to follow, verify
        each and bear it as a hypothesis; whether the hypotheses overflowed."""
        poses = proposals

        def scored(candidates):
            return screen(candidates, sightings, self.index, camera, self.model, self.recognized)[0]

        self.search.update(poses, scored)
        self._complete = False
        heads, probs, _ = self.search.clusters()
        alive = probs >= probs[0] * math.exp(-PRUNE) if len(probs) else probs > 0
        if int(alive.sum()) > self.max_hypotheses or not len(probs):
            return False
        births = []
        for head, prob in zip(heads[alive], probs[alive]):
            for v in self._verify(head[None], sightings, camera):
                pose = refine(v.pose, v.pairs, sightings, self.index, camera, self.model)
                if pose is not None:
                    h = self._hypothesis(pose, math.log(prob), index, False)
                    h.pairs = v.pairs
                    births.append(h)
        if not births:
            return False
        self._complete = not self.search.truncated
        self.search.clear()
        hyps = self.hypotheses_set
        return hyps.prune(hyps.items + births)

    def _record(self, index, stamp, detections, sightings, camera, results):
        """Decide the state and what is claimed, and say why for every detection."""
        hyps = self.hypotheses_set
        if not hyps:
            return self._search_record(index, stamp, detections, sightings)
        best = hyps.best
        if id(best) in results:
            result, assoc = results[id(best)]
        else:
            result, assoc = self._associate_best(sightings, camera)
        if not best.confirmed and index - best.born >= self.confirm_frames:
            best.confirmed = True
        self.state = next_state(self.state, self._evidence(best, sightings))
        poses = self.hypotheses
        probs = tuple(math.exp(h.weight) for h in hyps)
        if self.state is not State.TRACKING:
            self._claimed = False
            why = unclaimed_reason(self.state, len(hyps))
            return unclaimed_record(
                index, stamp, self.state, detections, sightings, poses, probs, why
            )
        first = not self._claimed
        self._claimed = True
        pairing = (self.index, result, assoc)
        protection = self._protection(best, sightings, camera)
        return claimed_record(
            index, stamp, detections, sightings, poses, probs, pairing, first, protection
        )

    def _protection(self, best: PoseHypothesis, sightings, camera) -> float:
        """The claimed pose's protection radius, metres (:func:`~vislandmark.tracking.
        integrity.claim_radius`)."""
        hyps = self.hypotheses_set
        stated = np.array([h.filter.stated_covariance for h in hyps])
        mixture = (hyps.means, stated, np.exp([h.weight for h in hyps]))
        f = best.filter
        fit = (f.mean, f.pose_covariance, best.pairs, f.considered.covariance)
        return claim_radius(
            mixture, fit, sightings, self.index, camera, self.model, self.integrity_risk
        )

    def _search_record(self, index, stamp, detections, sightings):
        """The record of a frame without hypotheses: ambiguous among the global search's
        poses, listing the best (:data:`LISTED`) and counting them all, or starting."""
        heads, probs, _ = self.search.clusters()
        self.state = next_state(self.state, Evidence(0, candidates=len(probs)))
        if self.state is not State.AMBIGUOUS:
            why = why_no_start(sightings, self.index)
            return unclaimed_record(index, stamp, self.state, detections, sightings, (), (), why)
        cov = np.diag([CLUSTER[0] ** 2, CLUSTER[0] ** 2, CLUSTER[1] ** 2])
        poses = tuple(Pose(*p, cov) for p in heads[: self.listed])
        why = unclaimed_reason(self.state, len(probs))
        return unclaimed_record(
            index,
            stamp,
            self.state,
            detections,
            sightings,
            poses,
            tuple(float(w) for w in probs[: self.listed]),
            why,
            count=len(probs),
        )

    def _associate_best(self, sightings, camera):
        """The best hypothesis's association of a frame it was not associated with (born in
        it): its joint result and best association."""
        f = self.hypotheses_set.best.filter
        (result,) = joint_associations(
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
        return result, result.best

    def _evidence(self, best: PoseHypothesis, sightings) -> Evidence:
        """What the frame shows of the best hypothesis, for the state's transition."""
        recovered, lost = self._watch(best, sightings)
        claimable = math.exp(best.weight) >= self.confidence and best.confirmed and self._complete
        return Evidence(
            len(self.hypotheses_set), recovered=recovered, lost=lost, claimable=claimable
        )

    def _unexplained_in(self, sightings) -> bool:
        """Whether the best hypothesis leaves a detection of a mapped target unexplained in a
        frame of two or more such detections: another pose may explain it, so proposals are
        sought."""
        on_map, free, _ = self._left_unpaired(self.hypotheses_set.best, sightings)
        return len(on_map) >= 2 and bool(free)

    def _watch(self, best: PoseHypothesis, sightings) -> tuple[bool, bool]:
        """Count the frames whose on-map detections the best hypothesis cannot explain:
        whether it pairs the frame again (recovered), and whether it is lost."""
        _, free, paired = self._left_unpaired(best, sightings)
        recovered = False
        if len(free) >= 2 and len(paired) < len(free):
            self._unexplained += 1
        elif paired:
            self._unexplained = 0
            recovered = True
        return recovered, self._unexplained >= self.lost_frames and best.confirmed

    def _left_unpaired(self, h: PoseHypothesis, sightings) -> tuple[list[int], list[int], set[int]]:
        """The frame's detections of mapped targets, those of them hypothesis ``h`` leaves
        unpaired (and not one object with a paired one), and those it pairs."""
        return sightings.left_unpaired(h.pairs, self.index)
