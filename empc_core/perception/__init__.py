"""Perception: cameras, segmenters and skill estimators, three registered kinds.

* a *camera* (``empc_register_cameras``) gives frames: colour, aligned depth, intrinsics and the
  camera's pose (:mod:`.frames`); built-ins ``fake`` (:mod:`.fake_camera`, renders a scene) and
  ``ros2`` (:mod:`.ros2_camera`, a ROS 2 camera over rosbridge, the ``ros`` extra);
  :mod:`.fake_camera_node` publishes a fake camera through the fake robot, to rehearse ``ros2`` on;
* a *segmenter* (``empc_register_segmenters``) finds the items and their masks in a frame
  (:mod:`.segmenter`); built-in ``classical`` (OpenCV, the ``vision`` extra);
* a *skill estimator* (``empc_register_skill_estimators``) predicts a skill's parameters from an
  item's crop, one stochastic prediction per call; the core runs the passes and the paper's
  confidence rule (:mod:`.estimation`); built-ins ``simulated`` (today's simulation,
  :mod:`.simulated`) and ``example`` (:mod:`.example_estimator`, an example, not a model).

:mod:`.projection` maps drawn pixels back into the robot's base frame; a :class:`.sight.Sight` is
what a decision saw, for the operator's monitor. Without perception
configured, a domain keeps its own simulated perception.
"""

from .estimation import (Assessment, Estimate, EstimateRequest, Prediction, SkillEstimator, assess, circular_mean,
                         estimate)
from .example_estimator import ExampleEstimator, ExampleEstimatorOptions
from .fake_camera import FakeCamera, FakeCameraOptions, Rendered, Scene, SceneItem, look_at, render
from .frames import Camera, CameraError, CameraInfo, Frame, frame_problem
from .projection import BasePoint, NoDepth, back_project, drawn_angle_to_yaw, nearest_depth, pixel_to_base, project
from .segmenter import ClassicalSegmenter, ClassicalSegmenterOptions, Segment, Segmenter, mask_iou
from .setup import PerceptionSetup
from .sight import Sight
from .simulated import SimulatedEstimator, SimulatedEstimatorOptions, SimulatedTruth

__all__ = ["Assessment", "Estimate", "EstimateRequest", "Prediction", "SkillEstimator", "assess", "circular_mean",
           "estimate", "ExampleEstimator", "ExampleEstimatorOptions", "FakeCamera", "FakeCameraOptions", "Rendered",
           "Scene", "SceneItem", "look_at", "render", "Camera", "CameraError", "CameraInfo", "Frame", "frame_problem",
           "BasePoint", "NoDepth", "back_project", "drawn_angle_to_yaw", "nearest_depth", "pixel_to_base", "project",
           "ClassicalSegmenter", "ClassicalSegmenterOptions", "Segment", "Segmenter", "mask_iou",
           "SimulatedEstimator", "SimulatedEstimatorOptions", "SimulatedTruth", "PerceptionSetup", "Sight"]
