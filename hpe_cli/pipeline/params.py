"""Every threshold of the per-frame pipeline: metres, degrees, ratios or counts (pixels only for
steps and windows on the image grid)."""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Params:
    """Parameters of the per-frame pipeline; defaults work for hands at 0.4–1.2 m."""

    # localisation
    min_depth_m: float = 0.25  # nearer depth is sensor noise
    max_depth_m: float = 1.6  # a hand farther away is not searched for
    localise_step_px: int = 4  # the search runs on every 4th pixel (160×120 for a Kinect frame)
    max_blobs: int = 6  # nearest blobs tried in turn (noise, a body) before giving up
    near_depth_percentile: float = 2.0  # a blob's nearest depth (%), robust to flying pixels
    min_hand_area_m2: float = 0.0025  # smallest image area of a hand (a fist seen edge-on)
    max_hand_area_m2: float = 0.09  # a blob larger than this is a body, not a hand
    track_radius_m: float = 0.15  # search radius around the previous palm centre
    hint_depth_window_px: int = 8  # a hint without depth: median depth within this of its pixel
    lock_recheck_frames: int = 5  # tracked frames between whole-frame searches (0: never)
    lock_fingerless_frames: int = 15  # tracked frames without a fingertip → search anew
    lock_radius_ratio: float = 1.35  # palm radius this far off the hand's → search anew
    lock_min_tips: int = 3  # frames with this many fingertips measure the hand's palm radius
    palm_radius_weight: float = 0.1  # a new frame's weight in the running mean of that radius
    surface_step_m: float = 0.03  # largest depth step between neighbours on one surface
    min_arm_width_m: float = 0.03  # a cut blob this wide is the arm (a finger is narrower)
    max_finger_width_m: float = 0.025  # an opening this wide removes the fingers
    coarse_grid_m: float = 0.003  # the finger-removing opening runs on a grid of this pitch
    # a blob without an arm cut: its hand end has clearly more thin (finger) pixels than its
    # other end, counted near each end on the search grid
    hand_end_region_ratio: float = 0.5  # thin pixels counted within this × hand_reach_m of an end
    hand_end_ratio: float = 2.0  # hand end: this × the other end's thin pixels + hand_end_margin
    hand_end_margin: int = 4  # hand end: this many thin grid pixels over hand_end_ratio × the other
    # preprocessing (§2.1)
    roi_half_size_m: float = 0.16  # half the side of the square region of interest
    min_roi_size_px: int = 8  # a region of interest narrower than this (image border): no hand
    hand_front_margin_m: float = 0.03  # mask starts this far in front of the hand's nearest depth
    hand_depth_band_m: float = 0.14  # depth threshold behind the nearest hand point
    closing_radius_m: float = 0.004  # morphological closing structuring element
    max_shadow_gap_m: float = 0.01  # a part this close to the hand, across a shadow, is the hand's
    hand_reach_m: float = 0.16  # the palm centre lies within this of the arm's free end
    free_end_step_px: int = 2  # the arm's free end is looked for on every 2nd pixel
    # the palm centre lies within a large hand's proximal phalanx (≈ 50 mm) and MCP → palm
    # centre (≈ 60 mm), with 20 mm to spare, of the end of what an opening max_finger_width_m
    # wide leaves (the webs of an open hand, the curled fingers of a fist); a forearm lies beyond
    palm_reach_m: float = 0.13  # palm centre → the free end of the hand's thick part: at most
    # under a fist the forearm may be as wide as the fist (its inscribed circle as large):
    # the palm is then the other circle nearer the free end, a blob of its own beyond a wrist,
    # where the largest has no wrist behind it. A wrist is about 0.7 × as broad as the hand
    # at the metacarpals (docs/hand-model.md), so its inscribed radius about 0.8 × a palm's
    palm_peak_ratio: float = 0.85  # the other circle: at least this × the largest radius
    palm_peak_separation_ratio: float = 1.2  # its centre this × the largest radius away or more
    palm_waist_m: float = 0.002  # the radius narrows at least this much between the two
    wrist_ratio: float = 0.8  # a wrist: a radius under this × the palm circle's
    wrist_search_ratio: float = 1.5  # looked for within this × its radius behind the palm centre
    min_palm_radius_px: float = 2.0  # a smaller inscribed circle is too few pixels for a palm
    # the inscribed circle of a palm seen edge-on is half the hand's thickness (26 mm on average,
    # docs/hand-model.md); a finger alone is no thicker than this (radii 7–12 mm)
    min_palm_radius_m: float = 0.012  # inscribed palm circle of a palm edge-on (smaller: a finger)
    max_palm_radius_m: float = 0.065  # inscribed palm circle of a large hand (a head is larger)
    palm_depth_disc_ratio: float = 0.5  # palm depth: median within this × palm radius of its centre
    palm_depth_offset_m: float = 0.012  # palm surface → palm mid-plane (half the thickness)
    carpus_window_px: int = 4  # carpus depth: median within this of its pixel (a 9×9 window)
    # which way the forearm lies along the hand's axis: where the arm goes on past the depth
    # band, else which side has several finger lobes, else what an erosion leaves
    arm_continuation_m: float = 0.08  # neighbours this far past the depth band continue the arm
    min_arm_continuation_pixels: int = 8  # fewer such pixels do not tell the forearm's side
    forearm_side_ratio: float = 2.0  # the forearm's side has at least this × the other's evidence
    finger_lobe_ratio: float = 1.6  # finger lobes lie beyond this × palm radius along the axis
    min_lobe_ratio: float = 0.2  # a lobe's area is at least (this × palm radius)² pixels
    min_finger_lobes: int = 2  # this many lobes on one side (at most one on the other): fingers
    forearm_width_ratio: float = 0.35  # forearm survives an erosion by this × palm radius
    # finger segmentation (§2.2)
    point_spacing_m: float = 0.003  # pixel-grid subsampling of the hand cloud
    min_hand_points: int = 30  # a hand cloud of fewer points is not segmented (no hand)
    neighbour_radius_m: float = 0.02  # radius of the neighbour count
    palm_distance_ratio: float = 1.15  # narrow points beyond this × palm radius are on fingers
    palm_plane_distance_m: float = 0.018  # narrow points this far off the palm plane are on fingers
    palm_plane_tolerance_m: float = 0.006  # palm points lie within this of the palm's plane
    palm_plane_samples: int = 256  # RANSAC planes tried for the palm's plane
    cluster_tolerance_m: float = 0.008  # euclidean clustering distance
    min_cluster_points: int = 12  # smaller clusters are noise
    max_cluster_points: int = 2000  # larger clusters are not a finger
    # fingertips (§2.3)
    knn: int = 8  # neighbours per point in the geodesic graph
    edge_max_m: float = 0.012  # τ: longest edge of the graph
    min_tip_palm_distance_m: float = 0.05  # tips nearer than this to the palm centre are rejected
    min_tip_palm_ratio: float = 1.6  # tips within this × palm radius of its centre are rejected
    max_cluster_splits: int = 2  # a cluster of touching fingers is split this many times at most
    finger_separation_m: float = 0.012  # a cluster's second tip lies this far off the first axis
    split_width_percentile: float = 95.0  # a second finger's extent off the first axis (percentile)
    min_finger_length_m: float = 0.025  # a cluster's second finger sticks out at least this far
    tip_patch_length_m: float = 0.03  # a curled tip seen as a patch of its own is at most this long
    # a finger curled toward the camera shows its PIP knuckle as a second geodesic maximum
    # behind its tip, the middle and distal phalanges back along the tip's path
    knuckle_path_length_m: float = 0.055  # PIP → tip along a finger: at most this (large hand)
    centering_radius_m: float = 0.01  # path centring range search (the paper's 1 cm)
    centering_max_points: int = 48  # path centring: the centroid of at most this many neighbours
    finger_radius_m: float = 0.008  # fingertip radius where it cannot be measured
    min_finger_radius_m: float = 0.006  # smallest measured fingertip radius (adults: 12–20 mm wide)
    max_finger_radius_m: float = 0.010  # largest measured fingertip radius (adults: 12–20 mm wide)
    # the tip joint: one radius back from the extremity along the finger, one behind its surface
    tip_axis_length_m: float = 0.02  # the finger's direction: over this much of its centred path
    extremity_search_ratio: float = 2.0  # full-resolution extremity: within this × point_spacing_m
    min_finger_image_px: float = 1.0  # fingertip axis this short in the image: it faces the camera
    finger_width_search_ratio: float = 3.0  # silhouette width measured out to this × finger radius
    tip_cap_window_px: int = 1  # the cap's surface depth: median within this of its pixel
    tip_cap_front_ratio: float = 1.5  # surface this × radius before the extremity is not the cap
    tip_cap_behind_ratio: float = 0.25  # cap this × radius behind the extremity: not in profile
    # the bone axis lies (2/π) × r behind the centred path (r: the proximal bones' radius),
    # moved at least finger_axis_offset_m along the viewing rays
    finger_axis_offset_m: float = 0.005  # centred path → bone axis: at least this far
    finger_taper: float = 1.25  # proximal bones' radius as a multiple of the fingertip's
    max_tips: int = 5  # at most this many fingertips, the farthest (geodesic) first
    # identity
    thumb_gap_min_tips: int = 4  # the thumb is told by its gap only among this many tips or more
    thumb_min_gap_deg: float = 25.0  # the thumb is set apart from the fingers by at least this
    thumb_flip_margin: float = 2.0  # a change of side: the widest gap this × the other end's gap
    thumb_flip_frames: int = 5  # frames in a row that must show the thumb on the other side
    identity_gate_deg: float = 35.0  # a tip farther from its finger's expected angle: unassigned

    def to_dict(self) -> dict:
        return asdict(self)
