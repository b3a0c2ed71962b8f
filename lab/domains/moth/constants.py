"""The moth arena's constants, each once, with its source.

000 (Boots & Fox 2013, §4.2, Fig. 3) gives the set-up: a tethered *Manduca sexta* on a
single-axis torque meter in a virtual flight arena "similar to that described in (Sponberg &
Daniel, 2012)"; a rendered forest of cylinders in a ring-shaped field; the moth starts at the
centre; fixed flight speed and visibility range; trials of at least 30 s; images in, rotation
out. Every number below is ours unless it says otherwise, chosen as a hawkmoth arena would be
(forward speeds of foraging *M. sexta* are 0.5-2 m/s; Sponberg et al. 2015, Science 348:1245).
``models/moth/generate.py`` writes the MJCF from these numbers; a test checks the committed
XML is what the generator writes today.
"""

from __future__ import annotations

import math

# ------------------------------------------------------------------------------ the forest
FOREST_INNER_RADIUS = 3.0  # m: the open centre the moth starts in (000: "the center of a ring-shaped field")
FOREST_OUTER_RADIUS = 25.0  # m: a 30 s flight at FLIGHT_SPEED that wanders stays among the trees
TREE_COUNT = 300  # cylinders planted by dart throwing: 0.16 per m^2, a mean spacing of ~2.5 m
TREE_MIN_GAP = 1.2  # m: the least clear gap between two trunks (a moth's turning radius fits through)
TREE_RADIUS_RANGE = (0.1, 0.3)  # m, uniform
TREE_HEIGHT = 6.0  # m: taller than the view's top edge within the visibility range
TREE_SHADE_RANGE = (0.05, 0.3)  # trunk grey levels, uniform: dark against the bright fog

# ------------------------------------------------------------------------------ the flight
FLIGHT_SPEED = 1.0  # m/s, fixed (000: "a fixed flight speed")
EYE_HEIGHT = 1.0  # m above the ground
MOTH_RADIUS = 0.05  # m: half a hawkmoth's ~10 cm wingspan; a trunk nearer than this is a collision
# The arena's yaw (the tether model): the torque meter's reading, calibrated as a commanded
# rotation rate (rad/s), turns the world through a virtual yaw inertia with damping, a first
# order lag (the arena's closed loop; Sponberg & Daniel 2012 integrate the measured torque the
# same way). The action is that commanded rotation, saturated at TOP_YAW_RATE.
YAW_TIME_CONSTANT = 0.1  # s: virtual inertia over damping
TOP_YAW_RATE = 3.0  # rad/s: the largest commanded rotation (a saccade's speed)
YAW_INERTIA = 1e-3  # kg m^2 (virtual; only the ratio to the damping matters)

# ------------------------------------------------------------------------------- the view
CONTROL_RATE_HZ = 20.0  # the arena's display and recording rate (ours; see the README for the measurement)
PHYSICS_TIMESTEP = 0.005  # s: 10 substeps per frame
EYE_CAMERA = "eye"
OVERHEAD_CAMERA = "overhead"  # the whole ring from above
FOLLOW_CAMERA = "above"  # straight down on the moth, following it: what videos show
FOLLOW_SPAN = 14.0  # m across the follow camera's view
EYE_FOVY = 60.0  # degrees vertical; with EYE_FRAME's 3:1 aspect, 120 degrees across
EYE_FRAME = (96, 32)  # width, height in pixels of the moth's view (small: the moth's eye resolves ~1-2 degrees)
# Visibility (000: "a fixed ... visibility range"): MuJoCo's linear fog, from clear to the fog's
# colour between these distances (metres; the MJCF states them as fractions of the model extent).
FOG_START = 2.0
FOG_END = 6.0
FOG_RGB = (0.75, 0.78, 0.8)
MODEL_EXTENT = FOREST_OUTER_RADIUS  # m, <statistic extent>: the fog's unit

# Degrees of the heading range a trial starts in (uniform over the circle).
START_HEADING_RANGE = (-math.pi, math.pi)
