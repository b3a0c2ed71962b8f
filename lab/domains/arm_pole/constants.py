"""The arm-held pole's constants, each once, with its source.

001 (Schaal 1997, §2.3, Figs 5-6) gives the set-up: a SARCOS anthropomorphic arm balances a
pole on its finger, "much heavier than the pole"; 60 Hz stereo vision tracks two colour blobs
on the pole with about 120 ms delay (7 frames); the command is the finger's Cartesian
acceleration, executed inexactly; trials end after 60 s of balancing. Every other number below
is ours, with the reason beside it. ``models/arm_pole/arm_pole.xml`` repeats the physical
constants (XML cannot import Python); ``tests/domains/test_arm_pole.py`` checks the compiled
model agrees.
"""

from __future__ import annotations

import numpy as np

GRAVITY = 9.81  # m/s^2
CONTROL_RATE_HZ = 60.0  # 001: 60 Hz vision, the rate of every measurement and command
PHYSICS_TIMESTEP = 1.0 / 600.0  # s: the lab's 600 Hz; the arm's servo runs at every physics step

# ------------------------------------------------------------------------------ the arm
# A 7-DoF anthropomorphic arm in the proportions of an adult's (shoulder 3, elbow 1, wrist 3),
# link masses of a SARCOS-class arm: together ~30x a 0.2 kg pole (001: "much heavier").
ARM_JOINTS = ("shoulder_flexion", "shoulder_abduction", "humeral_rotation", "elbow",
              "wrist_rotation", "wrist_flexion", "wrist_abduction")
LINK_MASSES = {"upper_arm": 3.5, "forearm": 2.2, "hand": 0.6}  # kg
UPPER_ARM_LENGTH = 0.30  # m
FOREARM_LENGTH = 0.30  # m
HAND_LENGTH = 0.12  # m, wrist to fingertip
SHOULDER_POSITION = (0.0, 0.0, 1.30)  # m, the arm's base in the world
# Joint torque limits (N m): the shoulder and elbow hold the arm against gravity (~15 N m at
# the shoulder) with room for ~15 m/s^2 at the fingertip; the wrist's are a tenth as strong.
# A command beyond that saturates (the limits matter; tests/domains/test_arm_pole.py).
TORQUE_LIMITS = (45.0, 45.0, 20.0, 30.0, 6.0, 6.0, 6.0)
JOINT_DAMPING = 0.1  # N m s/rad, in the real arm only: the controller's model lacks it
ACTUATOR_TIME_CONSTANT = 0.01  # s: torque tracks its command through a 10 ms lag (hydraulic valves)

# The home posture (the keyframe; IK for FINGERTIP_HOME with the finger pointing up, the
# upper arm 46 degrees below the horizontal, the hand at shoulder height).
HOME_POSTURE = (-0.804767, 0.0, 0.0, -1.443228, 0.0, -0.893597, 0.0)  # rad, ARM_JOINTS order
# The workspace: the fingertip's home, the centre of the task's coordinates (x forward, y left).
FINGERTIP_HOME = (0.45, 0.0, 1.40)  # m in the world
WORKSPACE_RADIUS = 0.30  # m: the fingertip farther than this from home is a failed trial ("rails")
SAFETY_RADIUS = 0.36  # m: beyond it the servo's safety stop pulls the fingertip home
MAX_ACCELERATION = 20.0  # m/s^2: the command's range per horizontal axis

# ----------------------------------------------------------------- the command path (servo)
# The operational-space servo: fingertip height and hand orientation held by PD loops, the
# arm's spare degree of freedom pulled to the home posture in the null space.
HEIGHT_GAINS = (400.0, 40.0)  # (1/s^2, 1/s): stiffness and damping of the height loop
ORIENTATION_GAINS = (400.0, 40.0)  # the same for the hand's orientation
POSTURE_GAINS = (25.0, 10.0)  # null-space pull to the home posture
# Deliberate inaccuracies of execution (001: "a command given to the robot is not executed with
# very high accuracy"): the servo's model of the arm has each link's mass off by up to
# MASS_ERROR (fixed per robot by ``robot_seed``), knows neither the pole nor the joint damping
# nor the actuator lag, and each torque carries Gaussian noise of TORQUE_NOISE of its limit.
MASS_ERROR = 0.15
TORQUE_NOISE = 0.01

# ------------------------------------------------------------------------------ the pole
# 001: "a large variety of physically different poles". A uniform rod standing on the
# fingertip on a passive 2-DoF joint; effective length 2/3 of its length.
POLE_LENGTH = 1.0  # m, the model's default
POLE_MASS = 0.2  # kg
POLE_RADIUS = 0.012  # m
POLE_DAMPING = 0.002  # N m s/rad at the pivot: a little friction
BLOB_FRACTIONS = (0.35, 0.95)  # the blobs' centres as fractions of the pole's length from the pivot
BLOB_RADIUS = 0.03  # m
POLES = {  # name -> (length m, mass kg); the experiment draws from these
    "short": (0.8, 0.15),
    "standard": (1.0, 0.2),
    "heavy": (1.0, 0.4),
    "long": (1.25, 0.25),
    "light": (0.9, 0.1),
}
FAIL_ANGLE = float(np.deg2rad(30.0))  # rad: a pole tilted past this in either direction has dropped
# The poles a config may ask for, from physical sense (ArmPoleConfig refuses others):
# - at 0.2 m the blobs (BLOB_RADIUS, at BLOB_FRACTIONS of the length) are one blob's diameter
#   apart and one radius clear of the finger; shorter, they merge into the hand;
# - at 1.25 m (001's longest pole here, POLES["long"]) both eyes still see both blobs from every
#   start the arm reaches with the pole tilted up to FAIL_ANGLE toward x or y
#   (tests/domains/test_arm_pole.py); at 1.3 m a blob left a frame at 0.2 rad when this bound
#   was chosen. A start out of view is refused at reset; a blob that leaves a frame during a
#   trial leaves the last measurement standing;
# - the mass from 0.01 kg (a thin rod) to 1 kg: the arm's links weigh 6.3 kg, and 001's arm is
#   "much heavier than the pole".
POLE_LENGTH_RANGE = (0.2, 1.25)  # m
POLE_MASS_RANGE = (0.01, 1.0)  # kg
# The largest fail angle: the tilts are the angles of the axis' projections, and the pivot's
# joint rates for a tilt rate grow as 1/cos(tilt) (ArmPoleTask.qpos_qvel); past 60 degrees
# the pole lies nearly flat and a start state's rates are ill-conditioned.
MAX_FAIL_ANGLE = float(np.deg2rad(60.0))  # rad

# ------------------------------------------------------------------------------ vision
# Two cameras 1.6 m in front of the workspace, facing the arm, 1.2 m apart (the demonstrator
# of 001 stood "in front of the two robot cameras").
EYES = ("left_eye", "right_eye")
EYE_FRAME = (640, 480)  # pixels (width, height)
EYE_FOVY = 50.0  # degrees
EYE_BASELINE = 1.20  # m: wide, so depth (x) is measured nearly as well as the rest
EYE_POSITION = (2.05, 0.0, 2.00)  # m: the midpoint between the eyes
EYE_TARGET = (0.45, 0.0, 1.95)  # m: where both look
VISION_DELAY = 7.0 / 60.0  # s, 001: "about 120ms", "7*1/60s"
# The fast path's centroid: Gaussian noise per coordinate, then quantised. A blob's image-moment
# centroid resolves a fraction of a pixel; rendered frames tracked by the rendered path land
# within ~0.1-0.4 px of the projected centre (perspective shifts a sphere's image outward).
PIXEL_NOISE = 0.15  # px
PIXEL_QUANTUM = 0.1  # px
BLOB_COLOURS = {"blob_low": (0.1, 0.85, 0.1), "blob_high": (0.85, 0.1, 0.85)}  # green, magenta
