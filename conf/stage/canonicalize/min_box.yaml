# The axes of a near-minimum-volume bounding box (boxes flush with the largest convex hull
# faces or along a principal axis), with a rule that keeps upright assets upright, first
# match wins (V* the smallest box volume found), after a shape of revolution (a dumbbell,
# a snowman), which is set on its own axis, turned about it to square what is not round:
#   1. the input's axes when their box is within (1 + keep) V*;
#   2. else, when the box rule 3 picks has an axis within keep_angle of an input axis,
#      the best turn about that input axis (it stays where it is);
#   3. else a principal box within (1 + keep) V* (a symmetric shape's symmetry axes),
#      or the smallest box.
# A turn or tilt is taken only when it squares the surface to the axes by min_gain (the
# area-weighted mean of max |normal . axis|): an organic asset whose smallest box sits
# askew (a long tail, swept wings) is not tipped over. The result is ordered and signed
# closest to the input's axes.
_target_: lightsq.stages.canonicalize.MinimumBox
keep: 0.1         # relative box volume the input's axes (or principal axes) may lose
tie: 0.001        # boxes within this relative volume tie; the one turning the input least wins
keep_angle: 10.0  # degrees within which a tilted box's axis counts as an input axis
min_gain: 0.03    # least gain in surface alignment (0.83 sphere .. 1 box) to turn at all
max_normals: 64   # hull face directions tried, largest total area first
revolution: 1.2   # a shape of revolution (turned samples at most this much farther off the
                  # surface than a second sample) is set on its own axis first; 0: off
revolution_gain: 0.02  # least gain in the share of surface square to the axes (within 5 degrees)
                       # to turn about that axis (a hat's box)
