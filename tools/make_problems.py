#!/usr/bin/env python3
"""Generate the problem files of colloc from the public data.

    python3 tools/make_problems.py [--data DIR] [--out DIR] [--quiet]

--data defaults to the repository's data/ and --out to its problems/, both
found from this script's location (tools/..), not the working directory.

Writes problems/davy_audu_1987.json (the flagship: Davy & Audu 1987, three
joints, nine muscles), its variants problems/davy_audu_1987_low_knee_damping.json
and problems/davy_audu_1987_plausible.json, and problems/knee_small.json (one joint, two muscles). Standard library only.
The data directory (data/, its sources in data/SOURCES.md) is read here, at
generation time; the Rust program reads only the JSON files this script writes.

Every number that goes into the files is computed below from
  - the paper's Tables 1 and 2 (transcribed in docs/model.md sections 5 and 3, and
    repeated in PAPER_* below),
  - OpenSim gait10dof18musc (geometry, path points, fibre and tendon lengths),
  - Winter's anthropometric table (segment lengths, masses, COM, radii of gyration),
  - the OpenSim subject01 walk (inverse kinematics, gait events),
and each file carries `notes` and `source` strings saying which.

The script also prints a geometry check: muscle-tendon lengths and moment
arms at four poses from (1) a 3-D replica of the OpenSim model (which must
reproduce gait10dof18musc_mtu_geometry_derived.csv), (2) the planar
simplification with OpenSim's point set, (3) the planar point set used here,
unscaled and scaled.
"""

import argparse
import csv
import json
import math
import os
import statistics
import sys

# ---------------------------------------------------------------------------
# Tunable choices (the objective weights will be tuned: change them here).
# ---------------------------------------------------------------------------
ANGLE_WEIGHT = 1.0e3            # H on angle errors, 1/(rad^2 s), each joint
VELOCITY_WEIGHT = 1.0           # H on velocity errors, s/rad^2, each joint
TERMINAL_ANGLE_WEIGHT = 10.0    # B on terminal angle errors, 1/rad^2
TERMINAL_VELOCITY_WEIGHT = 0.1  # B on terminal velocity errors, s^2/rad^2
ENERGY_WEIGHT = 1.0e-3          # G, per J of metabolic energy
STIMULATION_RATE_WEIGHT = 1.0e-4  # weight of int (ds/dt)^2 dt, s
KNEE_DAMPING = 3.17             # N m s/rad; the paper's value (sensitive, docs/model.md section 11)
LOW_KNEE_DAMPING = 0.5          # N m s/rad; the variant file's value

SUBJECT_HEIGHT_M = 1.6
SUBJECT_MASS_KG = 80.0
GRAVITY = 9.81

GRID_T0, GRID_TF, GRID_NODES = 0.0, 0.45, 101
SMALL_NODES = 21
REFERENCE_MARGIN_S = 0.15       # reference extends this far beyond [toe-off, toe-off + tf]

# Gait events of subject01's right leg (data/SOURCES.md: force plate, vertical force > 20 N).
TOE_OFF_S = 0.165
HEEL_STRIKE_S = 0.618
NEXT_TOE_OFF_S = 1.41

# Swing range used to decide OpenSim's conditional path points (deg): nominal
# ranges, widened to include the measured swing range where it is larger.
SWING_RANGE_DEG = {"hip_flexion_r": (-20.0, 35.0), "knee_angle_r": (-70.0, 0.0)}

# Specific tension for A_m = P / sigma, Pa.
SPECIFIC_TENSION_PA = 0.3e6
TENDON_STRAIN_AT_P = 0.049      # OpenSim / Millard tendon strain at max isometric force
YIELD_FORCE_RATIO = 1.33
MUSCLE_DENSITY = 1000.0

# Ipopt settings measured on the flagship (2-core box, trapezoidal, 101 nodes):
# adaptive mu 73 iterations vs 114 monotone; AMD ordering in MUMPS the fastest.
SOLVER = {"name": "ipopt", "scheme": "trapezoidal", "muscle_dynamics": "implicit",
          "ipopt": {"tol": 1e-6, "max_iter": 1000, "mu_strategy": "adaptive", "mumps_pivot_order": 0},
          "start_stimulation": 0.02}
SIMULATION = {"substeps": 8, "calcium": 0.01}
# Defaults of schema.rs / model::muscle::Smoothing, written out so the files
# stay reproducible if the defaults change.
SMOOTHING = {"tendon_slack": 0.02, "parallel_slack_m": 0.002, "branch_blend": 0.05, "yield_margin": 0.08}
BOUNDS = {"calcium": [0.0, 1.0], "ce_length_norm": [0.3, 2.0], "stimulation": [0.0, 1.0],
          "velocity_rad_per_s": [-50.0, 50.0]}

# ---------------------------------------------------------------------------
# The paper (docs/model.md sections 3 and 5), muscles in the paper's order k = 1..9.
# ---------------------------------------------------------------------------
MUSCLES = [  # (our name, OpenSim name)
    ("iliopsoas", "iliopsoas_r"),
    ("hamstrings", "hamstrings_r"),
    ("rectus_femoris", "rect_fem_r"),
    ("gastrocnemius", "gastroc_r"),
    ("biceps_femoris_sh", "bifemsh_r"),
    ("vasti", "vasti_r"),
    ("tibialis_anterior", "tib_ant_r"),
    ("soleus", "soleus_r"),
    ("gluteus_maximus", "glut_max_r"),
]
PAPER_B8 = [1049, 1601, 525, 994, 400, 1214, 235, 1905, 1312]
PAPER_B1 = [9.6, 9.6, 11.6, 6.9, 9.6, 11.6, 6.9, 6.9, 9.6]
PAPER_B2 = [0.11, 0.12, 0.11, 0.13, 0.13, 0.14, 0.12, 0.11, 0.13]
PAPER_B5 = [0.23, 0.252, 0.35, 0.38, 0.247, 0.088, 0.198, 0.312, 0.24]
PAPER_B9 = [11.5, 11.5, 15.5, 11.5, 9.5, 15.5, 9.5, 9.5, 11.5]
PAPER_B11 = [0.575, 0.575, 0.7, 0.625, 0.425, 0.7, 0.425, 0.425, 0.575]
PAPER_B13 = [0.25, 0.25, 0.23, 0.21, 0.22, 0.25, 0.24, 0.23, 0.24]
# c: muscle 5 unreadable -> 200 (slow, like tibialis anterior); muscle 9 missing -> 275
# (intermediate, like iliopsoas).
PAPER_C = [275, 300, 275, 200, 200, 200, 200, 275, 275]
PAPER_C_FILLED = {4: "unreadable in Table 1; 200 as for the other slow muscle, tibialis anterior",
                  8: "missing in Table 1; 275 as for the other intermediate one-joint hip muscle, iliopsoas"}
# k5: muscle 9 unreadable -> 5.85 (as iliopsoas).
PAPER_K5 = [5.85, 5.4, 8.25, 1.3, 1.6, 6.8, 6.5, 9.1, 5.85]
PAPER_K5_FILLED = {8: "unreadable in Table 1; 5.85 as for iliopsoas"}
PAPER_K6 = 15.0
# Fibre type (fast-twitch %) from the b1/b9/b11 pattern (docs/model.md section 5).
FAST_TWITCH = [50, 50, 70, 50, 30, 70, 30, 30, 50]

PAPER_JOINTS = [  # name, k1, k2, k3, k4, th1, th2, c1 (Table 2, paper's angle conventions)
    ("hip", 2.6, 5.8, 8.7, 1.3, -0.52, 1.92, 1.09),
    ("knee", 3.1, 5.9, 10.5, 11.8, -1.92, 0.1, KNEE_DAMPING),
    ("ankle", 2.0, 5.0, 9.0, 5.0, 0.52, 1.92, 0.943),
]

# OpenSim geometry (gait10dof18musc_joints.csv, data/SOURCES.md caveat for the knee).
HIP_IN_PELVIS = (-0.0707, -0.0661)
ANKLE_IN_TIBIA = (0.0, -0.43)
# The knee pin. "caveat": the usual planar simplification of data/SOURCES.md, a pin
# at (-0.0045, -0.397) in femur_r with the tibia frame origin on it. "fitted":
# the pin (a point C of femur_r and c of tibia_r) that best reproduces, in the
# least-squares sense over the swing's knee range, the motion of OpenSim's
# CustomJoint (whose tibia origin slides with knee angle); tibia points are
# then taken relative to c. The fitted pin reproduces OpenSim's knee moment
# arms much better (see the geometry check this script prints).
KNEE_PIN = "caveat"
KNEE_PIN_CAVEAT = (-0.0045, -0.397)
KNEE_FIT_RANGE_DEG = (-70, 5)
# OpenSim's moving path points (rect_fem_r-P3, vas_int_r-P4 on the tibia:
# splines of knee angle standing in for the patella). "mean_knee": frozen at
# the spline value for the mean swing knee angle. "fitted": a fixed tibia
# point fitted (Gauss-Newton) to the knee moment arm of the 3-D OpenSim path
# over KNEE_FIT_RANGE_DEG at hip = ankle = 0 (pairs with KNEE_PIN = "fitted").
MOVING_POINTS = "mean_knee"
SUBTALAR_IN_TALUS = (-0.04877, -0.04195)
MTP_IN_CALCN = (0.1788, -0.002)

BODY_TO_SEGMENT = {"pelvis": "pelvis", "femur_r": "thigh", "tibia_r": "shank",
                   "calcn_r": "foot", "talus_r": "foot"}
COORD_INDEX = {"hip_flexion_r": 0, "knee_angle_r": 1, "ankle_angle_r": 2}


def sig(x, n=6):
    """x rounded to n significant digits (for readable files)."""
    if x == 0 or not math.isfinite(x):
        return float(x)
    return float(f"{x:.{n}g}")


def rnd(x, d=6):
    return float(round(x, d)) + 0.0


# ---------------------------------------------------------------------------
# Reading the data.
# ---------------------------------------------------------------------------
def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class SimmSpline:
    """OpenSim's SimmSpline: the cubic interpolating spline of Forsythe,
    Malcolm & Moler, end conditions from third divided differences."""

    def __init__(self, x, y):
        n = len(x)
        self.x, self.y = list(x), list(y)
        b, c, d = [0.0] * n, [0.0] * n, [0.0] * n
        if n < 3:
            b[0] = b[-1] = (y[-1] - y[0]) / (x[-1] - x[0])
            self.b, self.c, self.d = b, c, d
            return
        nm1 = n - 1
        d[0] = x[1] - x[0]
        c[1] = (y[1] - y[0]) / d[0]
        for i in range(1, nm1):
            d[i] = x[i + 1] - x[i]
            b[i] = 2.0 * (d[i - 1] + d[i])
            c[i + 1] = (y[i + 1] - y[i]) / d[i]
            c[i] = c[i + 1] - c[i]
        b[0] = -d[0]
        b[nm1] = -d[n - 2]
        c[0] = c[nm1] = 0.0
        if n > 3:
            c[0] = c[2] / (x[3] - x[1]) - c[1] / (x[2] - x[0])
            c[nm1] = c[n - 2] / (x[nm1] - x[n - 3]) - c[n - 3] / (x[n - 2] - x[n - 4])
            c[0] = c[0] * d[0] * d[0] / (x[3] - x[0])
            c[nm1] = -c[nm1] * d[n - 2] * d[n - 2] / (x[nm1] - x[n - 4])
        for i in range(1, n):
            t = d[i - 1] / b[i - 1]
            b[i] -= t * d[i - 1]
            c[i] -= t * c[i - 1]
        c[nm1] /= b[nm1]
        for i in range(n - 2, -1, -1):
            c[i] = (c[i] - d[i] * c[i + 1]) / b[i]
        b[nm1] = (y[nm1] - y[n - 2]) / d[n - 2] + d[n - 2] * (c[n - 2] + 2.0 * c[nm1])
        for i in range(nm1):
            b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i])
            d[i] = (c[i + 1] - c[i]) / d[i]
            c[i] *= 3.0
        c[nm1] *= 3.0
        d[nm1] = d[n - 2]
        self.b, self.c, self.d = b, c, d

    def __call__(self, v):
        x = self.x
        n = len(x)
        if n < 3:
            return self.y[0] + self.b[0] * (v - x[0])
        if v <= x[0]:
            k = 0
        elif v >= x[-1]:
            k = n - 1
        else:
            k = max(i for i in range(n - 1) if x[i] <= v)
        dx = v - x[k]
        return self.y[k] + dx * (self.b[k] + dx * (self.c[k] + dx * self.d[k]))


def spline_of(fn):
    if fn is None:
        return None
    if "x" in fn and "y" in fn:
        return SimmSpline(fn["x"], fn["y"])
    if fn.get("type") == "Constant":
        v = fn["value"]
        return lambda q: v
    if fn.get("type") == "Linear":
        a, b = fn["coefficients"]
        return lambda q: a * q + b
    raise ValueError(f"unknown function {fn}")


class Data:
    def __init__(self, root):
        self.root = root
        p = lambda name: os.path.join(root, name)
        self.model = json.load(open(p("gait10dof18musc_model.json")))
        self.muscles_csv = {r["muscle"]: r for r in read_csv(p("gait10dof18musc_muscles_r.csv"))}
        self.points_csv = read_csv(p("gait10dof18musc_pathpoints_r.csv"))
        self.derived = read_csv(p("gait10dof18musc_mtu_geometry_derived.csv"))
        self.winter = {r["segment"]: r for r in read_csv(p("winter_anthropometry_leg.csv"))}
        self.ik = read_csv(p("opensim_subject01_walk_IK_deg.csv"))
        self.joints_csv = {r["joint"]: r for r in read_csv(p("gait10dof18musc_joints.csv"))}
        self.muscle_json = {m["name"]: m for m in self.model["muscles"]}
        knee = next(j for j in self.model["joints"] if j["name"] == "knee_r")
        tr = {t["name"]: t for t in knee["spatial_transform"]}
        self.knee_tx = spline_of(tr["translation1"]["function"])
        self.knee_ty = spline_of(tr["translation2"]["function"])
        self.check_constants()

    def check_constants(self):
        """The geometry constants above must be the data's."""
        j = self.joints_csv
        close = lambda a, b: all(abs(u - v) < 1e-9 for u, v in zip(a, b))
        assert close(HIP_IN_PELVIS, (float(j["hip_r"]["parent_offset_x"]), float(j["hip_r"]["parent_offset_y"])))
        assert close(ANKLE_IN_TIBIA, (float(j["ankle_r"]["parent_offset_x"]), float(j["ankle_r"]["parent_offset_y"])))
        assert close(SUBTALAR_IN_TALUS, (float(j["subtalar_r"]["parent_offset_x"]), float(j["subtalar_r"]["parent_offset_y"])))
        assert close(MTP_IN_CALCN, (float(j["mtp_r"]["parent_offset_x"]), float(j["mtp_r"]["parent_offset_y"])))
        for jj in self.model["joints"]:
            if jj["name"] == "subtalar_r":
                assert all(v == 0.0 for fr in jj["frames"] for v in fr["orientation"]), "subtalar is oriented"

    def ik_column(self, name):
        return [float(r[name]) for r in self.ik]

    def ik_times(self):
        return [float(r["time"]) for r in self.ik]


# ---------------------------------------------------------------------------
# Geometry: a 3-D replica of OpenSim's leg (check) and the planar model.
# ---------------------------------------------------------------------------
def rot(a, p):
    c, s = math.cos(a), math.sin(a)
    return (c * p[0] - s * p[1], s * p[0] + c * p[1])


def opensim_points(data, mname, q):
    """Active path points of an OpenSim muscle at q = (hip, knee, ankle) rad,
    3-D, in the pelvis frame (OpenSim's own kinematics: knee CustomJoint
    translation, conditional and moving points)."""
    hip, knee, ankle = q
    hip_o = (HIP_IN_PELVIS[0], HIP_IN_PELVIS[1], 0.0835)
    knee_o_f = (data.knee_tx(knee), data.knee_ty(knee))
    out = []
    for pp in data.muscle_json[mname]["path_points"]:
        body = pp["body"].split("/")[-1]
        if pp["type"] == "ConditionalPathPoint":
            ci = COORD_INDEX[pp["coordinate"].split("/")[-1]]
            lo, hi = pp["range"]
            if not (lo <= q[ci] <= hi):
                continue
        if pp["type"] == "MovingPathPoint":
            loc = (spline_of(pp["x_spline"])(knee), spline_of(pp["y_spline"])(knee), spline_of(pp["z_spline"])(knee))
        else:
            loc = tuple(pp["location"])
        out.append(place3d(body, loc, hip_o, knee_o_f, hip, knee, ankle))
    return out


def place3d(body, loc, hip_o, knee_o_f, hip, knee, ankle):
    if body == "pelvis":
        return loc
    xy = (loc[0], loc[1])
    z = loc[2] + hip_o[2]
    if body == "femur_r":
        p = rot(hip, xy)
        return (hip_o[0] + p[0], hip_o[1] + p[1], z)
    ko = rot(hip, knee_o_f)
    if body == "tibia_r":
        p = rot(hip + knee, xy)
        return (hip_o[0] + ko[0] + p[0], hip_o[1] + ko[1] + p[1], z)
    ao = rot(hip + knee, ANKLE_IN_TIBIA)
    z_talus = 0.0
    if body == "calcn_r":
        xy = (xy[0] + SUBTALAR_IN_TALUS[0], xy[1] + SUBTALAR_IN_TALUS[1])
        z_talus = 0.00792
    p = rot(hip + knee + ankle, xy)
    return (hip_o[0] + ko[0] + ao[0] + p[0], hip_o[1] + ko[1] + ao[1] + p[1], z + z_talus)


def polyline_length(pts):
    return sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))


class Planar:
    """The planar linkage of colloc (src/model/linkage.rs): pelvis points
    relative to the hip centre, each moving segment's frame at its proximal
    joint, absolute angle = tilt + cumulative joint angles."""

    def __init__(self, distal, tilt=0.0):
        self.distal = distal  # {"thigh": (x, y), "shank": (x, y)}
        self.tilt = tilt

    def point(self, seg, p, q):
        a = self.tilt
        if seg == "pelvis":
            return rot(a, p)
        a += q[0]
        o = (0.0, 0.0)
        if seg == "thigh":
            r = rot(a, p)
            return (o[0] + r[0], o[1] + r[1])
        k = rot(a, self.distal["thigh"])
        a += q[1]
        if seg == "shank":
            r = rot(a, p)
            return (k[0] + r[0], k[1] + r[1])
        an = rot(a, self.distal["shank"])
        a += q[2]
        r = rot(a, p)
        return (k[0] + an[0] + r[0], k[1] + an[1] + r[1])

    def length(self, path, q):
        return polyline_length([self.point(s, p, q) for s, p in path])


def moment_arms(length_fn, q, h=1e-5):
    out = []
    for j in range(3):
        qp, qm = list(q), list(q)
        qp[j] += h
        qm[j] -= h
        out.append(-(length_fn(qp) - length_fn(qm)) / (2 * h))
    return out


# ---------------------------------------------------------------------------
# Building the problem.
# ---------------------------------------------------------------------------
class Builder:
    def __init__(self, data, log):
        self.d = data
        self.log = log
        self.notes = []
        self.gait_windows()
        self.knee_pin()
        self.scales()
        self.segments()
        self.paths()
        self.muscle_params()

    # -- gait events, reference, pelvis ------------------------------------
    def gait_windows(self):
        d = self.d
        t = d.ik_times()
        in_swing = [i for i, v in enumerate(t) if TOE_OFF_S <= v <= HEEL_STRIKE_S]
        self.swing_idx = in_swing
        mean = lambda col: statistics.mean(d.ik_column(col)[i] for i in in_swing)
        self.tilt_deg = mean("pelvis_tilt")
        self.mean_knee_deg = mean("knee_angle_r")
        rng = lambda col: (min(d.ik_column(col)[i] for i in in_swing), max(d.ik_column(col)[i] for i in in_swing))
        self.measured_range = {c: rng(c) for c in ("hip_flexion_r", "knee_angle_r", "ankle_angle_r")}
        self.swing_range = {}
        for c, (lo, hi) in SWING_RANGE_DEG.items():
            mlo, mhi = self.measured_range[c]
            self.swing_range[c] = (float(min(lo, math.floor(mlo))), float(max(hi, math.ceil(mhi))))
        # Forward speed: least-squares slope of pelvis_tx over the swing window.
        ts = [t[i] for i in in_swing]
        xs = [d.ik_column("pelvis_tx")[i] for i in in_swing]
        tm, xm = statistics.mean(ts), statistics.mean(xs)
        self.forward_speed = sum((a - tm) * (b - xm) for a, b in zip(ts, xs)) / sum((a - tm) ** 2 for a in ts)
        self.stride_frequency = 1.0 / (NEXT_TOE_OFF_S - TOE_OFF_S)
        # Reference window.
        lo, hi = TOE_OFF_S - REFERENCE_MARGIN_S, TOE_OFF_S + GRID_TF + REFERENCE_MARGIN_S
        self.ref_idx = [i for i, v in enumerate(t) if lo - 1e-9 <= v <= hi + 1e-9]
        self.ref_time = [rnd(t[i] - TOE_OFF_S, 6) for i in self.ref_idx]
        self.ref_deg = {j: [d.ik_column(c)[i] for i in self.ref_idx]
                        for j, c in (("hip", "hip_flexion_r"), ("knee", "knee_angle_r"), ("ankle", "ankle_angle_r"))}
        self.log(f"swing window {TOE_OFF_S}..{HEEL_STRIKE_S} s: {len(in_swing)} IK samples; "
                 f"mean pelvis_tilt {self.tilt_deg:.3f} deg, mean knee {self.mean_knee_deg:.2f} deg")
        self.log("measured swing ranges (deg): " + ", ".join(f"{c} {a:.1f}..{b:.1f}" for c, (a, b) in self.measured_range.items()))
        self.log(f"forward speed {self.forward_speed:.4f} m/s, stride frequency {self.stride_frequency:.5f} Hz")
        self.log(f"reference: {len(self.ref_idx)} samples, t = {self.ref_time[0]} .. {self.ref_time[-1]} s")

    # -- the knee pin ----------------------------------------------------------
    def knee_pin(self):
        """Knee pin: C in femur_r, c in tibia_r (the tibia point on the pin)."""
        d = self.d
        if KNEE_PIN == "caveat":
            self.pin_femur, self.pin_tibia = KNEE_PIN_CAVEAT, (0.0, 0.0)
        elif KNEE_PIN == "fitted":
            # Least squares over the knee range: C - R(th) c = O(th) (OpenSim's tibia origin in femur_r).
            rows, rhs = [], []
            for deg in range(KNEE_FIT_RANGE_DEG[0], KNEE_FIT_RANGE_DEG[1] + 1):
                t = math.radians(deg)
                cs, sn = math.cos(t), math.sin(t)
                rows += [[1.0, 0.0, -cs, sn], [0.0, 1.0, -sn, -cs]]
                rhs += [d.knee_tx(t), d.knee_ty(t)]
            x = solve_least_squares(rows, rhs)
            self.pin_femur, self.pin_tibia = (x[0], x[1]), (x[2], x[3])
        else:
            raise ValueError(f"KNEE_PIN = {KNEE_PIN!r}: expected 'caveat' or 'fitted'")
        C, c = self.pin_femur, self.pin_tibia
        err = 0.0
        for deg in range(KNEE_FIT_RANGE_DEG[0], KNEE_FIT_RANGE_DEG[1] + 1):
            t = math.radians(deg)
            r = rot(t, c)
            err = max(err, math.hypot(C[0] - r[0] - d.knee_tx(t), C[1] - r[1] - d.knee_ty(t)))
        self.pin_error = err
        self.ankle_in_shank = (ANKLE_IN_TIBIA[0] - c[0], ANKLE_IN_TIBIA[1] - c[1])
        self.log(f"knee pin ({KNEE_PIN}): femur_r {tuple(round(v, 5) for v in C)}, tibia_r {tuple(round(v, 5) for v in c)}; "
                 f"largest distance from OpenSim's tibia motion over knee {KNEE_FIT_RANGE_DEG} deg: {1e3 * err:.2f} mm")

    # -- scale factors -----------------------------------------------------
    def scales(self):
        w = self.d.winter
        H = SUBJECT_HEIGHT_M
        self.thigh_len = float(w["thigh"]["segment_length_fraction_of_height"]) * H
        self.shank_len = float(w["leg (shank)"]["segment_length_fraction_of_height"]) * H
        self.s_thigh = self.thigh_len / math.hypot(*self.pin_femur)
        self.s_shank = self.shank_len / math.hypot(*self.ankle_in_shank)
        self.s_foot = self.s_shank
        self.scale = {"pelvis": 1.0, "thigh": self.s_thigh, "shank": self.s_shank, "foot": self.s_foot}
        self.log(f"scale factors: thigh {self.s_thigh:.5f}, shank {self.s_shank:.5f}, foot {self.s_foot:.5f}, pelvis 1")

    # -- segments ----------------------------------------------------------
    def segments(self):
        w = self.d.winter
        M = SUBJECT_MASS_KG
        knee = (self.s_thigh * self.pin_femur[0], self.s_thigh * self.pin_femur[1])
        ankle = (self.s_shank * self.ankle_in_shank[0], self.s_shank * self.ankle_in_shank[1])
        mtp = (self.s_foot * (MTP_IN_CALCN[0] + SUBTALAR_IN_TALUS[0]), self.s_foot * (MTP_IN_CALCN[1] + SUBTALAR_IN_TALUS[1]))
        self.knee, self.ankle, self.mtp = knee, ankle, mtp
        segs = []
        for name, row, distal, end in (("thigh", w["thigh"], knee, knee), ("shank", w["leg (shank)"], ankle, ankle),
                                       ("foot", w["foot"], None, mtp)):
            m = float(row["mass_fraction_of_body"]) * M
            f = float(row["com_from_proximal_fraction"])
            length = math.hypot(*end)
            rg = float(row["rgyr_about_com_fraction"]) * length
            com = (f * end[0], f * end[1])
            seg = {"name": name, "mass_kg": sig(m), "com_m": [rnd(com[0]), rnd(com[1])], "inertia_kg_m2": sig(m * rg * rg)}
            if distal is not None:
                seg["distal_joint_m"] = [rnd(distal[0]), rnd(distal[1])]
            what = {"thigh": "hip -> knee", "shank": "knee -> ankle", "foot": "ankle -> metatarsal head II (OpenSim mtp joint)"}[name]
            seg["source"] = (f"Winter (winter_anthropometry_leg.csv, row '{row['segment']}'): mass {row['mass_fraction_of_body']} x {M:g} kg; "
                             f"COM at {row['com_from_proximal_fraction']} of the {what} line ({length:.4f} m) from the proximal joint; "
                             f"inertia about COM m ({row['rgyr_about_com_fraction']} x {length:.4f} m)^2. "
                             + {"thigh": f"Distal joint: the pin knee {self.pin_txt()} in femur_r, scaled by {self.s_thigh:.5f} "
                                         f"= Winter thigh 0.245 H / |knee| ({math.hypot(*self.pin_femur):.5f} m).",
                                "shank": f"Distal joint: OpenSim ankle {ANKLE_IN_TIBIA} in tibia_r{self.tibia_shift_txt()}, scaled by {self.s_shank:.5f} "
                                         f"= Winter shank 0.246 H / {math.hypot(*self.ankle_in_shank):.5f} m.",
                                "foot": f"Frame at the ankle (talus_r); calcn_r points offset by the subtalar weld {SUBTALAR_IN_TALUS}, "
                                        f"scaled by the shank's factor {self.s_foot:.5f}; the mtp joint {MTP_IN_CALCN} in calcn_r "
                                        f"stands in for the head of metatarsal II."}[name])
            segs.append(seg)
        self.segs = segs

    # -- muscle paths --------------------------------------------------------
    def paths(self):
        d = self.d
        self.path = {}        # our name -> [(segment, (x, y)) unscaled, in segment frames]
        self.path_notes = {}
        mean_knee = math.radians(self.mean_knee_deg)
        for ours, osim in MUSCLES:
            pts, notes = [], []
            for pp in d.muscle_json[osim]["path_points"]:
                body = pp["body"].split("/")[-1]
                seg = BODY_TO_SEGMENT[body]
                name = pp["name"]
                if pp["type"] == "MovingPathPoint":
                    fx, fy = spline_of(pp["x_spline"]), spline_of(pp["y_spline"])
                    loc = (fx(mean_knee), fy(mean_knee))
                    loc0 = (fx(0.0), fy(0.0))
                    pts.append((seg, self.to_segment(body, loc)))
                    if MOVING_POINTS == "fitted":
                        fitted, rms = self.fit_moving_point(osim, pts, len(pts) - 1)
                        pts[-1] = (seg, fitted)
                        notes.append(f"{name} (MovingPathPoint on {body}, a spline of knee angle) replaced by the fixed point "
                                     f"({fitted[0]:.5f}, {fitted[1]:.5f}) of the shank frame fitted to the 3-D OpenSim knee moment arm over "
                                     f"knee {KNEE_FIT_RANGE_DEG[0]}..{KNEE_FIT_RANGE_DEG[1]} deg (rms error {1e3 * rms:.1f} mm)")
                    elif MOVING_POINTS == "mean_knee":
                        notes.append(f"{name} (MovingPathPoint on {body}, a spline of knee angle) frozen at its spline value for the "
                                     f"mean swing knee angle {self.mean_knee_deg:.1f} deg: ({loc[0]:.5f}, {loc[1]:.5f}) "
                                     f"(at knee 0: ({loc0[0]:.5f}, {loc0[1]:.5f}))")
                    else:
                        raise ValueError(f"MOVING_POINTS = {MOVING_POINTS!r}: expected 'mean_knee' or 'fitted'")
                    continue
                loc = (pp["location"][0], pp["location"][1])
                if pp["type"] == "ConditionalPathPoint":
                    coord = pp["coordinate"].split("/")[-1]
                    lo, hi = (math.degrees(v) for v in pp["range"])
                    slo, shi = self.swing_range[coord]
                    if lo <= slo and shi <= hi:
                        notes.append(f"{name} (ConditionalPathPoint, {coord} in [{lo:.1f}, {hi:.1f}] deg) kept: active over the whole swing range [{slo:g}, {shi:g}] deg")
                        pts.append((seg, self.to_segment(body, loc)))
                    elif hi < slo or lo > shi:
                        notes.append(f"{name} (ConditionalPathPoint, {coord} in [{lo:.1f}, {hi:.1f}] deg) dropped: inactive over the whole swing range [{slo:g}, {shi:g}] deg")
                    else:
                        notes.append(f"{name} (ConditionalPathPoint, {coord} in [{lo:.1f}, {hi:.1f}] deg) dropped: it would switch inside the swing range "
                                     f"[{slo:g}, {shi:g}] deg (a kink in L(q)); the path runs straight from the previous point to the next")
                    continue
                pts.append((seg, self.to_segment(body, loc)))
            self.path[ours] = pts
            self.path_notes[ours] = notes

    def fit_moving_point(self, osim, pts, i):
        """A fixed shank-frame point for pts[i] (the rest of the path as far as
        it is built; the fit runs over the knee range at hip = ankle = 0)."""
        model = Planar({"thigh": self.pin_femur, "shank": self.ankle_in_shank})
        knees = [math.radians(k) for k in range(KNEE_FIT_RANGE_DEG[0], KNEE_FIT_RANGE_DEG[1] + 1, 5)]
        f3 = lambda qq: polyline_length(opensim_points(self.d, osim, qq))
        target = [moment_arms(f3, [0.0, k, 0.0])[1] for k in knees]
        assert self.d.muscle_json[osim]["path_points"][-1]["type"] == "MovingPathPoint", "the moving point must be the insertion"

        def residual(p):
            path = pts[:i] + [(pts[i][0], p)]
            return [moment_arms(lambda qq: model.length(path, qq), [0.0, k, 0.0])[1] - t for k, t in zip(knees, target)]

        p = list(pts[i][1])
        for _ in range(30):
            r = residual(p)
            h = 1e-6
            jac = []
            for a in range(2):
                pp = list(p)
                pp[a] += h
                jac.append([(x - y) / h for x, y in zip(residual(pp), r)])
            rows = [[jac[0][m], jac[1][m]] for m in range(len(r))]
            step = solve_least_squares(rows, [-x for x in r])
            p = [p[0] + step[0], p[1] + step[1]]
            if math.hypot(*step) < 1e-9:
                break
        r = residual(p)
        return (p[0], p[1]), math.sqrt(sum(x * x for x in r) / len(r))

    def to_segment(self, body, loc):
        """A point of an OpenSim body in our (unscaled) segment frame."""
        if body == "pelvis":
            return (loc[0] - HIP_IN_PELVIS[0], loc[1] - HIP_IN_PELVIS[1])
        if body == "calcn_r":
            return (loc[0] + SUBTALAR_IN_TALUS[0], loc[1] + SUBTALAR_IN_TALUS[1])
        if body == "tibia_r":
            return (loc[0] - self.pin_tibia[0], loc[1] - self.pin_tibia[1])
        return (loc[0], loc[1])

    def pin_txt(self):
        return f"({self.pin_femur[0]:.5f}, {self.pin_femur[1]:.5f})"

    def tibia_shift_txt(self):
        c = self.pin_tibia
        if c == (0.0, 0.0):
            return ""
        return f" less the tibia's pin point ({c[0]:.5f}, {c[1]:.5f})"

    def scaled_path(self, ours):
        return [(s, (self.scale[s] * p[0], self.scale[s] * p[1])) for s, p in self.path[ours]]

    # -- muscle parameters ---------------------------------------------------
    def muscle_params(self):
        d = self.d
        unscaled = Planar({"thigh": self.pin_femur, "shank": self.ankle_in_shank})
        scaled = Planar({"thigh": self.knee, "shank": self.ankle})
        self.unscaled_model, self.scaled_model = unscaled, scaled
        factor = math.exp(1.53) - 1.0
        self.muscles = []
        self.lengths = {}
        for k, (ours, osim) in enumerate(MUSCLES):
            row = d.muscles_csv[osim]
            p_exact = PAPER_B8[k] * factor
            P = round(p_exact / 10.0) * 10.0
            lopt = float(row["optimal_fiber_length_m"])
            pen = float(row["pennation_at_optimal_rad"])
            lts = float(row["tendon_slack_length_m"])
            L_un = unscaled.length(self.path[ours], [0.0, 0.0, 0.0])
            path = self.scaled_path(ours)
            L_sc = scaled.length(path, [0.0, 0.0, 0.0])
            ratio = L_sc / L_un
            lce0 = lopt * math.cos(pen) * ratio
            lsr = lts * ratio
            b11 = PAPER_B11[k] * PAPER_B5[k] / lce0
            b12 = 0.33 * b11 / (1.0 + PAPER_B13[k])
            h = 1.28 * FAST_TWITCH[k] + 25.0
            self.lengths[ours] = dict(L_un=L_un, L_sc=L_sc, ratio=ratio, lce0=lce0, lsr=lsr, lopt=lopt, pen=pen, lts=lts)
            src = [f"Davy & Audu (1987) Table 1, muscle {k + 1} (docs/model.md section 5): b1, b2, b9, b13, k5, k6, c as printed"]
            if k in PAPER_C_FILLED:
                src.append(f"c {PAPER_C_FILLED[k]}")
            if k in PAPER_K5_FILLED:
                src.append(f"k5 {PAPER_K5_FILLED[k]}")
            src.append(f"P = b8 (e^1.53 - 1) = {PAPER_B8[k]} x {factor:.4f} = {p_exact:.1f} N, rounded to the nearest 10 N")
            src.append(f"lengths: OpenSim gait10dof18musc {osim} (gait10dof18musc_muscles_r.csv) optimal fibre {lopt} m x cos(pennation {pen:.4f}) "
                       f"and tendon slack {lts} m, both scaled by L_MTU(q=0) scaled/unscaled = {L_sc:.5f}/{L_un:.5f} = {ratio:.5f} "
                       f"(planar model, this path; as OpenSim's scale tool)")
            src.append(f"shortening rate b11' = b11 b5_paper / L_CE0 = {PAPER_B11[k]} x {PAPER_B5[k]} / {lce0:.5f} (the paper's absolute "
                       f"maximum shortening speed, docs/model.md section 11); lengthening b12 = 0.33 b11' / (1 + b13)")
            src.append(f"SE stretch at P = {TENDON_STRAIN_AT_P} L_SR (4.9 % tendon strain); L0 = L_CE0 + L_SR")
            src.append(f"A = P / {SPECIFIC_TENSION_PA / 1e6:g} MPa; heat rates Umberger-like, {FAST_TWITCH[k]} % fast-twitch: "
                       f"h = 1.28 x {FAST_TWITCH[k]} + 25 = {h:.1f} W/kg, f_A = 0.4 h, f_m = 0.6 h")
            src.append("path: OpenSim points (gait10dof18musc_pathpoints_r.csv, planar x-y) "
                       + ", ".join(f"{pp['name']} on {pp['body'].split('/')[-1]}" for pp in d.muscle_json[osim]["path_points"])
                       + "".join("; " + n for n in self.path_notes[ours]))
            self.muscles.append({
                "name": ours,
                "max_isometric_force_N": P,
                "optimal_ce_length_m": rnd(lce0),
                "tendon_slack_length_m": rnd(lsr),
                "tendon_stretch_at_max_force_m": rnd(TENDON_STRAIN_AT_P * lsr, 7),
                "active_state_rate": PAPER_B1[k],
                "length_tension_width": PAPER_B2[k],
                "excitation_rate_per_s": PAPER_B9[k],
                "shortening_rate_per_s": sig(b11),
                "lengthening_rate_per_s": sig(b12),
                "hill_a_over_p0": PAPER_B13[k],
                "yield_force_ratio": YIELD_FORCE_RATIO,
                "parallel_scale_N": PAPER_K5[k],
                "parallel_exponent_per_m": PAPER_K6,
                "rest_length_m": rnd(lce0 + lsr),
                "damping_N_s_per_m": float(PAPER_C[k]),
                "cross_section_area_m2": sig(P / SPECIFIC_TENSION_PA),
                "density_kg_per_m3": MUSCLE_DENSITY,
                "activation_heat_W_per_kg": sig(0.4 * h),
                "maintenance_heat_W_per_kg": sig(0.6 * h),
                "path": [{"segment": s, "point_m": [rnd(p[0]), rnd(p[1])]} for s, p in path],
                "source": ". ".join(src) + ".",
            })

    # -- the files -----------------------------------------------------------
    def joints(self):
        out = []
        for name, k1, k2, k3, k4, th1, th2, c1 in PAPER_JOINTS:
            j = {"name": name, "k1_N_m": k1, "k2_per_rad": k2, "k3_N_m": k3, "k4_per_rad": k4,
                 "theta1_rad": th1, "theta2_rad": th2, "damping_N_m_s_per_rad": c1}
            if name == "ankle":
                j["theta1_rad"] = rnd(th1 - math.pi / 2, 6)
                j["theta2_rad"] = rnd(th2 - math.pi / 2, 6)
                j["source"] = ("Davy & Audu (1987) Table 2 (docs/model.md section 3): k1 2.0, k2 5.0, k3 9.0, k4 5.0, c1 0.943; the paper's ankle angle is the "
                               "shank-foot angle, about 90 deg at neutral (range 30..110 deg = plantarflexion 60 .. dorsiflexion 20 deg), so in "
                               "our convention (dorsiflexion positive, 0 at neutral) theta = paper - pi/2: th1 = 0.52 - pi/2, th2 = 1.92 - pi/2")
            elif name == "knee":
                j["source"] = ("Davy & Audu (1987) Table 2 (docs/model.md section 3), knee angle negative in flexion as in the paper and OpenSim. "
                               f"Damping c1 = {c1} N m s/rad is the paper's; docs/model.md section 11: with this value the optimum recruits the vasti "
                               "to push the knee through its damping, with less the vasti stay silent as in the paper (sensitive; may be tuned)")
            else:
                j["source"] = "Davy & Audu (1987) Table 2 (docs/model.md section 3), hip flexion positive as in the paper and OpenSim"
            out.append(j)
        return out

    def objective(self, n):
        return {
            "angle_weight": [ANGLE_WEIGHT] * n,
            "velocity_weight": [VELOCITY_WEIGHT] * n,
            "terminal_angle_weight": [TERMINAL_ANGLE_WEIGHT] * n,
            "terminal_velocity_weight": [TERMINAL_VELOCITY_WEIGHT] * n,
            "energy_weight": ENERGY_WEIGHT,
            "muscle_mass_length": "optimal-fibre",
            "stimulation_rate_weight": STIMULATION_RATE_WEIGHT,
            "source": ("the paper gives no weights (docs/model.md section 2): chosen so tracking dominates (1 deg RMS of error on one joint costs "
                       f"{ANGLE_WEIGHT * math.radians(1) ** 2 * GRID_TF:.3g} over 0.45 s); the small penalty on ds/dt removes the "
                       "node-to-node control chatter of trapezoidal collocation (docs/model.md section 11). Muscle mass W_m = rho A_m L_CE0 (optimal fibre length): heat rates are per kilogram of fibre; the paper's 'rest length of the muscle' (fibre and tendon) would make the nine groups 34.8 kg instead of 10.2 kg. Set at the top of tools/make_problems.py"),
        }

    def hip_path(self, amplitude=0.0254):
        return {
            "forward_speed_m_per_s": rnd(self.forward_speed, 5),
            "vertical_amplitude_m": amplitude,
            "stride_frequency_hz": rnd(self.stride_frequency, 6),
            "phase_rad": 0.1,
            "source": (f"eq. (18) y = h sin(4 pi f t + b), h = 2.54 cm and b = 0.1 rad from the paper; f = 1/({NEXT_TOE_OFF_S} - {TOE_OFF_S}) s "
                       "from subject01's successive right toe-offs (data/SOURCES.md); t = 0 at toe-off. Forward speed: least-squares slope of "
                       "pelvis_tx over the swing window (subject01 walked on a treadmill, so it is near 0); a constant forward speed has "
                       "no inertial effect"),
        }

    def common(self):
        return {
            "smoothing": dict(SMOOTHING),
            "initial_state": {"calcium": None, "ce_length_norm": None, "from_static": False, "free_penalty": 1.0},
            "joint_damping_velocity": "segment",
            "bounds": {k: list(v) for k, v in BOUNDS.items()},
            "solver": json.loads(json.dumps(SOLVER)),
            "simulation": dict(SIMULATION),
        }

    def flagship(self):
        tilt = math.radians(self.tilt_deg)
        notes = [
            "Reconstruction of Davy & Audu (1987), J. Biomech. 20(2):187-201, swing phase of gait; model as read in docs/model.md. Generated by tools/make_problems.py from data/ (see data/SOURCES.md); do not edit by hand.",
            "Conventions: planar, x anterior, y superior, angles counter-clockwise about +z (seen from the right). Joint angles as OpenSim's: hip_flexion_r (flexion positive), knee_angle_r (negative in flexion), ankle_angle_r (dorsiflexion positive). Absolute segment angle = pelvis tilt + cumulative joint angles.",
            f"Geometry: OpenSim gait10dof18musc (right leg). Hip centre {HIP_IN_PELVIS} m in the pelvis frame; pelvis path points are given relative to it, unscaled (pelvis scale 1). Knee: {self.knee_note()} Ankle at {ANKLE_IN_TIBIA} in tibia_r; the foot frame is talus_r (origin at the ankle); calcn_r points are moved by the subtalar weld offset {SUBTALAR_IN_TALUS} (the weld's orientation is zero in this model); z coordinates are dropped.",
            f"Scaling to Winter's segment lengths for a {SUBJECT_HEIGHT_M} m subject: thigh 0.245 H = {self.thigh_len:.4f} m over the hip-to-knee-pin distance {math.hypot(*self.pin_femur):.5f} m (s = {self.s_thigh:.5f}), shank 0.246 H = {self.shank_len:.4f} m over the knee-pin-to-ankle distance {math.hypot(*self.ankle_in_shank):.5f} m (s = {self.s_shank:.5f}); each segment's distal joint and path points are scaled by its factor.",
            f"Foot scaled by the shank's factor {self.s_foot:.5f}: Winter's 0.152 H is the heel-to-toe foot length, a different measure from the model's ankle-to-mtp distance ({math.hypot(MTP_IN_CALCN[0] + SUBTALAR_IN_TALUS[0], MTP_IN_CALCN[1] + SUBTALAR_IN_TALUS[1]):.4f} m), so it gives no clean scale; the shank's factor keeps the ankle muscles' geometry (calcaneal and tibial points) in proportion.",
            f"Masses, COM and inertias from Winter's fractions for {SUBJECT_MASS_KG:g} kg (see each segment's source); COM on the joint-to-joint line, inertia about the COM = m (radius-of-gyration fraction x joint-to-joint length)^2; foot: ankle to the mtp joint (head of metatarsal II).",
            f"Pelvis tilt: constant, the mean of subject01's pelvis_tilt over the swing window {TOE_OFF_S}..{HEEL_STRIKE_S} s = {self.tilt_deg:.3f} deg. OpenSim's pelvis_tilt is a rotation of the pelvis about +z, the same sense as ours, so the absolute thigh angle is pelvis_tilt + hip_flexion as in OpenSim and the value is used directly.",
            "Conditional path points: no switching inside the motion (smooth geometry). Each was kept if active over the whole swing range of its coordinate, dropped if inactive over all of it or if it would switch inside it: " + f"swing ranges used hip {self.swing_range['hip_flexion_r']} deg, knee {self.swing_range['knee_angle_r']} deg (nominal ranges -20..35 and -70..0 deg, widened to include the measured {self.measured_range['hip_flexion_r'][0]:.1f}..{self.measured_range['hip_flexion_r'][1]:.1f} and {self.measured_range['knee_angle_r'][0]:.1f}..{self.measured_range['knee_angle_r'][1]:.1f}). iliopsoas psoas_r-P3 kept; rect_fem_r-P2 and vas_int_r-P3 dropped (inactive); med_gas_r-P2 dropped (switches at knee -45 deg): the gastrocnemius then runs straight from the femoral origin to the calcaneus.",
            "Moving path points (rect_fem_r-P3, vas_int_r-P4 on the tibia, the patellar ligament insertion as splines of knee angle, read from gait10dof18musc_model.json and evaluated with OpenSim's SimmSpline): "
            + (f"frozen at their spline values for the mean swing knee angle {self.mean_knee_deg:.2f} deg." if MOVING_POINTS == "mean_knee" else
               f"each replaced by a fixed shank point fitted to the 3-D OpenSim knee moment arm over knee {KNEE_FIT_RANGE_DEG[0]}..{KNEE_FIT_RANGE_DEG[1]} deg."),
            "Muscle constants: Table 1 (docs/model.md section 5) b1, b2, b9, b11, b13, c, k5, k6; P = b8 (e^1.53 - 1) rounded to the nearest 10 N; c of muscle 5 (unreadable) = 200 as the slow tibialis anterior, c of muscle 9 (missing) = 275 as the intermediate iliopsoas; k5 of muscle 9 (unreadable) = 5.85.",
            "Muscle lengths: the paper's b5 are inconsistent with these public paths (soleus b5 = 0.312 m exceeds its whole muscle-tendon length, 0.29 m), so L_CE0 and L_SR are OpenSim's optimal fibre length x cos(pennation) and tendon slack length, scaled like OpenSim's scale tool by L_MTU(q = 0) scaled / unscaled of the planar path used here.",
            "Muscle speed: the paper's absolute maximum shortening speed is kept: b11' = b11 b5_paper / L_CE0 (docs/model.md section 11: with modern short fibres and the paper's b11 the knee cannot follow), b12 = 0.33 b11' / (1 + b13) (the C1 join of the branches).",
            f"SE: stretch at P = {TENDON_STRAIN_AT_P} x L_SR (4.9 % strain at P, the common OpenSim/Millard value); yield ratio {YIELD_FORCE_RATIO}. PE rest length L0 = L_CE0 + L_SR.",
            f"Cross-section A = P / {SPECIFIC_TENSION_PA / 1e6:g} MPa (specific tension). Heat rates Umberger-like from the fibre type the b1/b9/b11 pattern suggests: rectus femoris and vasti 70 % fast-twitch, biceps short head, tibialis anterior and soleus 30 %, the rest 50 %; h = 1.28 FT% + 25 W/kg, f_A = 0.4 h, f_m = 0.6 h; density {MUSCLE_DENSITY:g} kg/m^3.",
            f"Reference: subject01 walk IK (opensim_subject01_walk_IK_deg.csv, 60 Hz), hip_flexion_r, knee_angle_r, ankle_angle_r (already in our convention), from {REFERENCE_MARGIN_S} s before toe-off ({TOE_OFF_S} s) to {REFERENCE_MARGIN_S} s after the end of the grid, as time since toe-off; the margin gives the spline proper end velocities (docs/model.md section 11).",
            f"Grid 0..{GRID_TF} s, {GRID_NODES} nodes: the paper's 0.45 s swing sampled every 0.0045 s. The measured swing is {HEEL_STRIKE_S - TOE_OFF_S:.3f} s, so the grid ends {1000 * (HEEL_STRIKE_S - TOE_OFF_S - GRID_TF):.0f} ms before heel strike.",
            "Initial muscle state (eq. (5)) specified: the state static optimization's forces at toe-off imply (from_static), each muscle's CE in isometric equilibrium carrying its static force, so the muscles start with the force the initial moments need and nothing is given away (a free initial state lets the optimum start tibialis anterior fully activated at no cost); docs/model.md section 11: an arbitrary small initial calcium already gives forces near 0.1 P.",
            f"Knee damping {KNEE_DAMPING} N m s/rad (the paper's); the joint damping (16) acts on the distal segment's absolute angular velocity (joint_damping_velocity segment), the paper's 'angular velocity of the limb'; the predicted vasti activity is sensitive to both (docs/model.md section 11).",
            "Smoothing, bounds: the defaults of src/problem/schema.rs, written out.",
        ]
        f = {
            "name": "davy_audu_1987",
            "description": "Swing phase of gait, Davy & Audu (1987): planar pelvis-thigh-shank-foot, hip path (18), nine muscle groups in the paper's order, OpenSim gait10dof18musc geometry scaled to Winter's 1.6 m / 80 kg subject, subject01's swing as the reference.",
            "notes": notes,
            "gravity_m_per_s2": GRAVITY,
            "subject": {"mass_kg": SUBJECT_MASS_KG, "height_m": SUBJECT_HEIGHT_M,
                        "source": "the paper's subject (1.6 m, 80 kg) whose segments Winter's ratios give"},
            "linkage": {
                "pelvis_tilt_rad": rnd(tilt, 6),
                "hip_path": self.hip_path(),
                "segments": self.segs,
                "source": "OpenSim gait10dof18musc geometry (gait10dof18musc_joints.csv), Winter's anthropometry (winter_anthropometry_leg.csv); pelvis tilt = mean subject01 pelvis_tilt over swing",
            },
            "joints": self.joints(),
            "muscles": self.muscles,
            "reference": {
                "time_s": self.ref_time,
                "angles_deg": self.ref_deg,
                "source": f"opensim_subject01_walk_IK_deg.csv (OpenSim Pipelines/Gait10dof18musc subject01_walk_IK.mot), time since right toe-off at {TOE_OFF_S} s; hip = hip_flexion_r, knee = knee_angle_r, ankle = ankle_angle_r, deg",
            },
            "grid": {"t0_s": GRID_T0, "tf_s": GRID_TF, "nodes": GRID_NODES},
            "objective": self.objective(3),
        }
        f.update(self.common())
        f["initial_state"]["from_static"] = True
        return order(f)

    def knee_small(self):
        d = self.d
        # The fixed thigh is the "pelvis": its frame is the femur frame, points relative to the knee centre.
        tilt = math.atan2(-self.knee[0], -self.knee[1])  # rotates the knee->hip line to vertical
        thigh_dir = rot(tilt, (-self.knee[0], -self.knee[1]))
        assert abs(thigh_dir[0]) < 1e-12 and thigh_dir[1] > 0
        shank, foot = self.segs[1], self.segs[2]
        ms, mf = shank["mass_kg"], foot["mass_kg"]
        cs = shank["com_m"]
        cf = [self.ankle[0] + foot["com_m"][0], self.ankle[1] + foot["com_m"][1]]  # foot at neutral ankle
        m = ms + mf
        c = [(ms * cs[0] + mf * cf[0]) / m, (ms * cs[1] + mf * cf[1]) / m]
        inertia = shank["inertia_kg_m2"] + ms * math.dist(cs, c) ** 2 + foot["inertia_kg_m2"] + mf * math.dist(cf, c) ** 2
        seg = {"name": "shank", "mass_kg": sig(m), "com_m": [rnd(c[0]), rnd(c[1])], "inertia_kg_m2": sig(inertia),
               "source": "the flagship's shank and foot lumped (foot at ankle angle 0, OpenSim's neutral, near the swing mean "
                         f"{self.mean_ankle():.1f} deg): mass sum, combined COM, inertia by the parallel-axis theorem"}
        muscles = []
        for mm in self.muscles:
            if mm["name"] not in ("vasti", "biceps_femoris_sh"):
                continue
            mm = json.loads(json.dumps(mm))
            path = []
            for p in mm["path"]:
                if p["segment"] == "thigh":
                    path.append({"segment": "pelvis", "point_m": [rnd(p["point_m"][0] - self.knee[0]), rnd(p["point_m"][1] - self.knee[1])]})
                elif p["segment"] == "shank":
                    path.append(p)
                else:
                    raise ValueError(f"{mm['name']}: unexpected segment {p['segment']}")
            mm["path"] = path
            mm["source"] = ("the flagship's " + mm["name"] + " (davy_audu_1987.json), femur points moved to the fixed thigh "
                            "('pelvis' here), relative to the knee centre. Flagship source: " + mm["source"])
            muscles.append(mm)
        knee_joint = next(j for j in self.joints() if j["name"] == "knee")
        notes = [
            "A tiny test problem derived from davy_audu_1987.json by tools/make_problems.py: one joint (knee), one moving segment, two muscles (vasti, extensor; biceps_femoris_sh, flexor) with the flagship's parameters.",
            f"The thigh is fixed and vertical: the 'pelvis' segment of this problem is the flagship's (scaled) thigh, its path points are given relative to the knee centre, and pelvis_tilt = {tilt:.6f} rad turns the knee-to-hip line (the femur frame's pin knee {self.pin_txt()} scaled) vertical. The hip path is off (amplitude 0): the knee is fixed in space.",
            "The moving segment is the shank with the foot lumped in at ankle angle 0.",
            f"Reference: subject01's knee_angle_r over the same window as the flagship's (from {REFERENCE_MARGIN_S} s before toe-off to {REFERENCE_MARGIN_S} s after the end of the grid); the dynamics differ from the walk (fixed thigh), so it is a smooth flexion-extension to follow, not a measured motion of this system.",
            f"Grid 0..{GRID_TF} s, {SMALL_NODES} nodes; weights as the flagship's.",
            "Initial state: from_static true, as the flagship's: each muscle starts in isometric equilibrium carrying the force static optimization gives it at t0, with the calcium that force needs. With the muscle state free (the earlier file) the optimizers could start a tendon stretched beyond its maximum force at no cost (conjugate gradients started the biceps short head at 5503 N, its maximum 1450 N, with zero calcium), and the problem had two families of optima (near 7.5 and near 9.5) between which meshes and schemes jumped (docs/convergence.md).",
        ]
        f = {
            "name": "knee_small",
            "description": "Knee only: shank+foot swinging from a fixed vertical thigh, vasti and biceps femoris short head; a small, fast test problem.",
            "notes": notes,
            "gravity_m_per_s2": GRAVITY,
            "linkage": {
                "pelvis_tilt_rad": rnd(tilt, 8),
                "hip_path": self.hip_path(amplitude=0.0),
                "segments": [seg],
                "source": "davy_audu_1987.json's thigh (fixed) and shank+foot",
            },
            "joints": [knee_joint],
            "muscles": muscles,
            "reference": {
                "time_s": self.ref_time,
                "angles_deg": {"knee": self.ref_deg["knee"]},
                "source": f"opensim_subject01_walk_IK_deg.csv knee_angle_r, deg, time since right toe-off at {TOE_OFF_S} s",
            },
            "grid": {"t0_s": GRID_T0, "tf_s": GRID_TF, "nodes": SMALL_NODES},
            "objective": self.objective(1),
        }
        f.update(self.common())
        f["initial_state"]["from_static"] = True
        return order(f)

    def knee_note(self):
        if KNEE_PIN == "caveat":
            return (f"a pin at {self.pin_txt()} m in femur_r, the usual planar simplification (data/SOURCES.md caveat: OpenSim's knee CustomJoint "
                    f"slides the tibia origin with knee angle; this pin is {1e3 * self.pin_error:.1f} mm from it at worst over knee "
                    f"{KNEE_FIT_RANGE_DEG[0]}..{KNEE_FIT_RANGE_DEG[1]} deg, and it overestimates the knee flexors' moment arms in mid-swing, "
                    "see problems/README.md); the tibia frame origin is at the knee.")
        return (f"a pin fitted by least squares to OpenSim's knee CustomJoint over knee {KNEE_FIT_RANGE_DEG[0]}..{KNEE_FIT_RANGE_DEG[1]} deg: "
                f"at {self.pin_txt()} m in femur_r and ({self.pin_tibia[0]:.5f}, {self.pin_tibia[1]:.5f}) m in tibia_r (largest distance "
                f"from OpenSim's tibia motion {1e3 * self.pin_error:.1f} mm); the shank frame origin is on the pin, so tibia_r points "
                "are shifted by the tibia's pin point.")

    def mean_ankle(self):
        return statistics.mean(self.d.ik_column("ankle_angle_r")[i] for i in self.swing_idx)

    # -- the check -----------------------------------------------------------
    def geometry_report(self):
        d = self.d
        lines = []
        derived = {(r["pose"], r["muscle"]): r for r in d.derived}
        poses = []
        for r in d.derived:
            key = (r["pose"], float(r["hip_deg"]), float(r["knee_deg"]), float(r["ankle_deg"]))
            if key not in poses:
                poses.append(key)
        worst = 0.0
        for pose, h, k, a in poses:
            q = [math.radians(h), math.radians(k), math.radians(a)]
            lines.append(f"\npose {pose} (hip {h:g}, knee {k:g}, ankle {a:g} deg): L_MTU (m) and moment arms hip/knee/ankle (mm)")
            lines.append(f"  {'muscle':18s} {'OpenSim csv':>27s} | {'3-D replica':>27s} | {'planar, OpenSim pts':>27s} | {'planar, ours unscaled':>27s} | {'ours scaled':>27s}")
            for ours, osim in MUSCLES:
                r = derived[(pose, osim)]
                L_csv = float(r["mtu_length_m"])
                ma_csv = [float(r["moment_arm_hip_m"]), float(r["moment_arm_knee_m"]), float(r["moment_arm_ankle_m"])]
                f3 = lambda qq, o=osim: polyline_length(opensim_points(d, o, qq))
                L3, ma3 = f3(q), moment_arms(f3, q)
                worst = max(worst, abs(L3 - L_csv), *(abs(x - y) for x, y in zip(ma3, ma_csv)))
                # planar with OpenSim's active set at this pose (moving points at this knee angle)
                fpo = lambda qq, o=osim: self.planar_opensim_length(o, qq)
                Lpo, mapo = fpo(q), moment_arms(fpo, q)
                fu = lambda qq, m=ours: self.unscaled_model.length(self.path[m], qq)
                Lu, mau = fu(q), moment_arms(fu, q)
                sp = self.scaled_path(ours)
                fs = lambda qq, p=sp: self.scaled_model.length(p, qq)
                Ls, mas = fs(q), moment_arms(fs, q)
                cell = lambda L, ma: f"{L:7.4f} {ma[0] * 1e3:6.1f} {ma[1] * 1e3:6.1f} {ma[2] * 1e3:6.1f}"
                lines.append(f"  {ours:18s} {cell(L_csv, ma_csv)} | {cell(L3, ma3)} | {cell(Lpo, mapo)} | {cell(Lu, mau)} | {cell(Ls, mas)}")
        lines.append(f"\n3-D replica vs gait10dof18musc_mtu_geometry_derived.csv: largest difference {worst * 1e3:.3f} mm")
        self.replica_error = worst
        # Tendon state over the swing (reference samples within the swing window).
        lines.append("\nneutral pose and swing: (L_MTU - L_CE0) / L_SR - 1 (tendon strain if the CE sat at its optimum; < 0 = slack),"
                     " and eps = (L_MTU - L_SR) / L_CE0 (CE length at which the tendon just takes up slack)")
        lines.append(f"  {'muscle':18s} {'q=0':>8s} {'swing min':>10s} {'swing max':>10s} {'eps q=0':>8s} {'eps min':>8s} {'eps max':>8s}")
        hip, knee, ankle = (d.ik_column(c) for c in ("hip_flexion_r", "knee_angle_r", "ankle_angle_r"))
        qs = [[math.radians(hip[i]), math.radians(knee[i]), math.radians(ankle[i])] for i in self.swing_idx]
        self.tendon_table = {}
        for mm in self.muscles:
            sp = self.scaled_path(mm["name"])
            lce0, lsr = mm["optimal_ce_length_m"], mm["tendon_slack_length_m"]
            L0 = self.scaled_model.length(sp, [0.0, 0.0, 0.0])
            Ls = [self.scaled_model.length(sp, qq) for qq in qs]
            st = lambda L: (L - lce0) / lsr - 1.0
            ep = lambda L: (L - lsr) / lce0
            self.tendon_table[mm["name"]] = (st(L0), st(min(Ls)), st(max(Ls)))
            lines.append(f"  {mm['name']:18s} {100 * st(L0):7.1f}% {100 * st(min(Ls)):9.1f}% {100 * st(max(Ls)):9.1f}% "
                         f"{ep(L0):8.3f} {ep(min(Ls)):8.3f} {ep(max(Ls)):8.3f}")
        return "\n".join(lines)

    def planar_opensim_length(self, osim, q):
        pts = []
        for pp in self.d.muscle_json[osim]["path_points"]:
            body = pp["body"].split("/")[-1]
            if pp["type"] == "ConditionalPathPoint":
                ci = COORD_INDEX[pp["coordinate"].split("/")[-1]]
                lo, hi = pp["range"]
                if not (lo <= q[ci] <= hi):
                    continue
            if pp["type"] == "MovingPathPoint":
                loc = (spline_of(pp["x_spline"])(q[1]), spline_of(pp["y_spline"])(q[1]))
            else:
                loc = (pp["location"][0], pp["location"][1])
            pts.append((BODY_TO_SEGMENT[body], self.to_segment(body, loc)))
        return self.unscaled_model.length(pts, q)


def solve_least_squares(rows, rhs):
    """Normal equations, Gauss-Jordan with partial pivoting (small systems)."""
    n = len(rows[0])
    m = [[sum(r[i] * r[j] for r in rows) for j in range(n)] + [sum(r[i] * b for r, b in zip(rows, rhs))] for i in range(n)]
    for i in range(n):
        p = max(range(i, n), key=lambda r: abs(m[r][i]))
        m[i], m[p] = m[p], m[i]
        for r in range(n):
            if r != i:
                f = m[r][i] / m[i][i]
                m[r] = [a - f * b for a, b in zip(m[r], m[i])]
    return [m[i][n] / m[i][i] for i in range(n)]


# Key order of the files (readability; the loader does not care).
KEY_ORDER = ["name", "description", "notes", "gravity_m_per_s2", "subject", "linkage", "joints", "joint_damping_velocity", "muscles",
             "smoothing", "reference", "grid", "initial_state", "objective", "bounds", "solver", "simulation"]


def order(f):
    return {k: f[k] for k in KEY_ORDER if k in f}


def dumps(obj, indent=0):
    """JSON with lists of numbers on one line."""
    sp = "  " * indent
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        items = [f'{sp}  {json.dumps(k)}: {dumps(v, indent + 1)}' for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + sp + "}"
    if isinstance(obj, list):
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in obj):
            return "[" + ", ".join(json.dumps(v) for v in obj) + "]"
        if not obj:
            return "[]"
        items = [f"{sp}  {dumps(v, indent + 1)}" for v in obj]
        return "[\n" + ",\n".join(items) + "\n" + sp + "]"
    return json.dumps(obj)


# The plausible variant's weights (issue 27): energy per joule, acceleration tracking s^3/rad^2.
PLAUSIBLE_ENERGY_WEIGHT = 1e-2
PLAUSIBLE_ACCELERATION_WEIGHT = 1e-2


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=os.path.join(here, "..", "data"))
    ap.add_argument("--out", default=os.path.join(here, "..", "problems"))
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()
    log = (lambda s: None) if args.quiet else (lambda s: print(s))
    b = Builder(Data(args.data), log)
    report = b.geometry_report()
    log(report)
    if b.replica_error > 5e-4:
        sys.exit(f"the 3-D replica does not reproduce the derived geometry file ({b.replica_error * 1e3:.2f} mm): check the frames")
    os.makedirs(args.out, exist_ok=True)
    flagship = b.flagship()
    # The same problem with less knee damping: docs/model.md section 11 measured that the
    # paper's 3.17 N m s/rad makes the optimum recruit the vasti; this variant
    # shows the paper's findings' sensitivity to that one value.
    low = json.loads(json.dumps(flagship))
    low["name"] = flagship["name"] + " (knee damping 0.5 N m s/rad)"
    for j in low["joints"]:
        if j["name"] == "knee":
            j["damping_N_m_s_per_rad"] = LOW_KNEE_DAMPING
            j["source"] = (j.get("source", "") + f" Damping lowered from the paper's {KNEE_DAMPING} to "
                           f"{LOW_KNEE_DAMPING} N m s/rad in this variant (sensitivity, docs/model.md section 11).").strip()
    low["notes"] = list(low.get("notes", [])) + [
        f"Variant of davy_audu_1987.json with knee damping {LOW_KNEE_DAMPING} N m s/rad instead of the paper's "
        f"{KNEE_DAMPING}: everything else is identical."]
    # The user's variant of issue 27 (docs/results.md, "Plausible forces"): the initial
    # forces carry the moments the dynamic model's muscles must make (inverse dynamics
    # minus the passive moments), joint accelerations tracked against the NERD-filtered
    # measured ones, the energy weighted ten times more, and the low knee damping.
    plausible = json.loads(json.dumps(low))
    plausible["name"] = flagship["name"] + " (toward plausible forces)"
    plausible["initial_state"]["from_static_subtract_passive"] = True
    obj = {}
    for k, v in plausible["objective"].items():
        if k == "energy_weight":
            v = PLAUSIBLE_ENERGY_WEIGHT
        if k == "source":
            obj["acceleration_weight"] = [PLAUSIBLE_ACCELERATION_WEIGHT] * 3
            v = (v + f" In this variant: energy weight {PLAUSIBLE_ENERGY_WEIGHT} /J, and the joint accelerations "
                 f"tracked against static optimization's NERD accelerations with weight "
                 f"{PLAUSIBLE_ACCELERATION_WEIGHT} s^3/rad^2 per joint (not in the paper).")
        obj[k] = v
    plausible["objective"] = obj
    plausible["notes"] = list(low.get("notes", [])) + [
        "Variant toward plausible forces (issue 27, docs/results.md): as the low-knee-damping variant, with the "
        "initial forces sharing the inverse-dynamics moments minus the passive ones "
        "(initial_state.from_static_subtract_passive), acceleration tracking and a larger energy weight."]
    for name, f in (("davy_audu_1987.json", flagship), ("davy_audu_1987_low_knee_damping.json", low),
                    ("davy_audu_1987_plausible.json", plausible), ("knee_small.json", b.knee_small())):
        path = os.path.join(args.out, name)
        with open(path, "w") as fh:
            fh.write(dumps(f) + "\n")
        log(f"wrote {os.path.normpath(path)}")


if __name__ == "__main__":
    main()
