"""The slotcar's constants, each once, with its source.

000 (Boots & Fox 2013, §4.1, Fig. 2) gives the track length (14 m), the 6-axis IMU on the
hood, the command (a number 0–255), the 10 Hz rate, the 5000 steps and the overhead-camera
expert. Everything else is ours, chosen as a 1:32 club slot car (Scalextric-sized: ~14 cm
long, 6 cm wide, ~80 g, a magnet under the chassis, a 12 V can motor through a 3:1 gear to a
solid rear axle) and named so here. ``models/slotcar/generate.py`` writes the MJCF from
these numbers (the XML cannot import Python; a test checks the committed XML is what the
generator writes today).
"""

from __future__ import annotations

import math

from lab.domains.slotcar.track import Segment, Track, arc, straight

# ----------------------------------------------------------------------------- the track
TRACK_LENGTH = 14.0  # m, 000 §4.1
# Our layout (000 shows only a photograph): a rounded rectangle 2 m deep whose corners have
# radii 0.6, 0.9, 0.4 and 0.7 m (counter-clockwise from the start), with a right-left-right
# chicane of radius 0.6 m and 30 degrees 0.8 m after the start line; its width closes the lap
# at TRACK_LENGTH.
TRACK_DEPTH = 2.0  # m
CORNER_RADII = (0.6, 0.9, 0.4, 0.7)  # m
CHICANE_RADIUS, CHICANE_DEGREES, START_TO_CHICANE = 0.6, 30.0, 0.8  # m, degrees, m


def _layout(width: float) -> tuple[Segment, ...]:
    r1, r2, r3, r4 = CORNER_RADII
    chicane_span = 4.0 * CHICANE_RADIUS * math.sin(math.radians(CHICANE_DEGREES))
    return (straight(START_TO_CHICANE), arc(CHICANE_RADIUS, -CHICANE_DEGREES), arc(CHICANE_RADIUS, 2 * CHICANE_DEGREES),
            arc(CHICANE_RADIUS, -CHICANE_DEGREES), straight(width - r4 - r1 - START_TO_CHICANE - chicane_span),
            arc(r1, 90.0), straight(TRACK_DEPTH - r1 - r2), arc(r2, 90.0), straight(width - r2 - r3), arc(r3, 90.0),
            straight(TRACK_DEPTH - r3 - r4), arc(r4, 90.0))


def _track() -> Track:
    # The lap's length grows by 2 m per metre of width: one linear step closes it exactly.
    trial = 5.0
    width = trial + (TRACK_LENGTH - sum(s.length for s in _layout(trial))) / 2.0
    return Track(_layout(width))


TRACK = _track()

# ------------------------------------------------------------------------------ the slot
SLOT_HALF_WIDTH = 0.00175  # m: a 3.5 mm slot (club track slots are 3-4 mm wide)
SLOT_DEPTH = 0.006  # m: the slot walls' height below the surface (ours)
WALL_RADIUS = SLOT_DEPTH / 2  # the walls are capsules lying along the slot, their tops at the surface
WALL_CHORD = 0.02  # m: the longest straight piece of wall along a curve (sagitta <= 0.13 mm at 0.4 m)
GUIDE_RADIUS = 0.0015  # m: a 3 mm guide pin, 0.25 mm clearance to either wall
GUIDE_DEPTH = 0.005  # m: how far the guide reaches into the slot

# ------------------------------------------------------------------------------- the car
# Body frame: origin at the guide pin on the track surface, x forward, z up.
CHASSIS_MASS = 0.065  # kg (body, motor, magnet)
CHASSIS_CENTRE = (-0.05, 0.0, 0.017)  # m, the chassis box's centre (its centre of mass)
CHASSIS_HALF_SIZE = (0.07, 0.03, 0.009)  # m
FRONT_AXLE_X, REAR_AXLE_X = -0.015, -0.095  # m: an 8 cm wheelbase
FRONT_WHEEL_RADIUS, REAR_WHEEL_RADIUS = 0.0095, 0.0105  # m
WHEEL_TRACK_HALF = 0.027  # m: the wheels' lateral offset from the centreline
REAR_WHEEL_HALF_WIDTH = 0.006  # m
AXLE_MASS = 0.012  # kg: rear axle, wheels, crown gear
TYRE_FRICTION = 1.2  # rubber tyres on a plastic track (ours)
SKID_FRICTION = 0.05  # the free-rolling front wheels, as a low-friction contact
GUIDE_FRICTION = 0.02  # the guide's braid in the slot's plastic walls (ours; MuJoCo uses the larger of the two)
SURFACE_FRICTION = 0.05  # the track's own: MuJoCo takes the larger of two geoms' coefficients
# The magnet pulls the chassis down with MAGNET_WEIGHTS times its weight (club magnets hold a
# 1:32 car with a few times its weight); MuJoCo's gravity compensation by a negative amount.
MAGNET_WEIGHTS = 2.0
AXLE_DAMPING = 2e-6  # N m s/rad: bearings and gear mesh (ours)

# ----------------------------------------------------------------------------- the motor
# A 12 V can motor (MuJoCo's dcmotor, voltage in command counts: 255 = the full supply) through
# a 3:1 pinion and crown to the rear axle; released throttle shorts the motor (dynamic braking),
# as the dcmotor does at zero voltage.
COMMAND_MAX = 255.0  # 000: "a number between 0 and 255"
MOTOR_STALL_TORQUE = 0.012  # N m at full supply (ours)
MOTOR_NO_LOAD_SPEED = 2500.0  # rad/s at full supply (~24 000 rpm, ours)
GEAR_RATIO = 3.0  # motor turns per axle turn (ours)

# ---------------------------------------------------------------------------- the sensing
CONTROL_RATE_HZ = 10.0  # 000 §4.1
PHYSICS_TIMESTEP = 0.002  # s (ours): 50 substeps per control step; the guide stays in its 3.5 mm slot at speed
IMU_POSITION = (-0.02, 0.0, 0.027)  # m: on the hood, in front of the chassis' centre (000 Fig. 2A)
OVERHEAD_CAMERA = "overhead"
OBSERVED_FRAME = (160, 90)  # width, height of the overhead view in race-seen observations (16:9, as the camera)
MARKER_HALF_SIZE = (0.02, 0.015, 0.001)  # m: the magenta roof marker the overhead camera tracks
# A guide blade swivels on the chassis within a stop; a car whose tail swings out past it
# twists the blade out of the slot (ours: club guides swivel by about +-45 degrees).
GUIDE_SWIVEL_LIMIT = math.radians(45.0)

# ----------------------------------------------------------------------- the default noise
# The seeded imprecision of 000 Fig. 2B (ours, sized so that an open-loop replay of the
# expert's commands loses phase within a few laps; tests/domains/test_slotcar.py):
IMU_NOISE_STD = {"gyro": 0.05, "accelerometer": 0.3}  # rad/s and m/s^2, a hobby MEMS IMU
SUPPLY_NOISE_COUNTS = 4.0  # the motor's supply, step to step (a hand-wound track power supply)
BUMP_FORCE_STD = 0.02  # N on the car's x and y, redrawn each control step (track joints, dust)
