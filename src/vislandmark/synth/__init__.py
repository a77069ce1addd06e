"""The simulated camera and scenes: frames with ground truth for the tests, benchmarks and demo.

A :class:`Scene` holds planar surfaces in a room — walls, clutter that is not a mark, and guide
marks (:data:`MARKS`) — in the world frame (x, y on the floor, z up, metres; ROS REP 103). A
:class:`Viewpoint` places the camera by the vehicle's pose; :func:`render` draws what it sees,
with the ground truth of every mark in view; :meth:`Scene.mark_map` is the localisation map of
the scene's marks.

The modules, each importing only those listed before it:

``marks``
    The mark models (:data:`MARKS`, :class:`MarkModel`, :class:`Feature`, :class:`Patch`),
    clutter and the rasterisation of planar textures (:func:`mark_texture`).
``response``
    The camera's response of thesis Table 4.1 (:func:`response`, :func:`inverse_response`,
    :data:`EXPOSURE`, :data:`RESPONSE_TABLE`).
``scene``
    The scene description (:class:`Wall`, :class:`Clutter`, :class:`MarkInstance` alias
    :class:`Placement`, :class:`Light`, :class:`Scene`, :class:`Viewpoint`) and the ground truth
    types (:class:`Frame`, :class:`MarkTruth`, :class:`FeatureTruth`).
``geometry``
    The camera's pose, face axes, the drawing canvas and the projection to pixels.
``truth``
    The ground truth of one mark in view.
``render``
    :func:`render`, :func:`render_mark`: surfaces, clipping, warping, compositing and the sensor.
``lab``
    The named scenes of thesis chapter 6 and the demo room (:func:`scene_names`,
    :func:`lab_scene`, :func:`render_lab`).
``drive``
    A simulated drive through the lab with drifting odometry (:func:`simulate_drive`,
    :class:`Drive`, :func:`shuttle_path`; any scene: :func:`drive_along`; an aisle of repeated
    marks: :mod:`~vislandmark.synth.aisle`), written as a ROS bag by
    :func:`vislandmark.apps.record_drive`.

Examples
--------
>>> frame = render_lab("switch-3.9m", seed=1)
>>> frame.image.shape, frame.image.dtype.name, [t.mark for t in frame.truth]
((480, 512), 'uint8', ['switch-plate'])
>>> [f.target for f in frame.truth[0].features]
['switch-plate']
"""

from .drive import Drive, drive_along, shuttle_path, simulate_drive
from .lab import lab_scene, render_lab, scene_names
from .marks import MARKS, Feature, MarkModel, Patch, mark_texture
from .render import render, render_mark
from .response import EXPOSURE, RESPONSE_TABLE, inverse_response, response
from .scene import (
    Clutter,
    FeatureTruth,
    Frame,
    Light,
    MarkInstance,
    MarkTruth,
    Placement,
    Scene,
    Viewpoint,
    Wall,
)

__all__ = [
    "EXPOSURE",
    "MARKS",
    "RESPONSE_TABLE",
    "Clutter",
    "Drive",
    "Feature",
    "FeatureTruth",
    "Frame",
    "Light",
    "MarkInstance",
    "MarkModel",
    "MarkTruth",
    "Patch",
    "Placement",
    "Scene",
    "Viewpoint",
    "Wall",
    "inverse_response",
    "lab_scene",
    "mark_texture",
    "render",
    "render_lab",
    "render_mark",
    "response",
    "scene_names",
    "shuttle_path",
    "simulate_drive",
    "drive_along",
]
