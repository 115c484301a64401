"""Wander-azimuth strapdown mechanization: navigation anywhere, the poles included (ROS-free).

``ins.mechanization: wander``. The same algorithm as the geodetic kernel of
:mod:`rins_ins.strapdown` (coning S4, rotation and sculling S6-S7, the velocity update
S8-S9), but in a local-level frame ``w`` that does not turn about the vertical relative
to the Earth, so nothing divides by ``cos(lat)`` and no ``tan(lat)`` appears:

    state: q_ew (w -> ECEF), h, v_w (velocity over the Earth in w axes), q_wb (b -> w)
    z_w = C_w_e (0, 0, 1)      (the Earth's axis in w: sin L = z_w[2], cos^2 L = z_x^2 + z_y^2)
    omega_ie_w = W z_w                                                          (W1)
    omega_ew_w = u x (K v),  K v = v_h / (N + h) + k (z_h . v) z_h,  no vertical part (W2)
    k = (1/(M+h) - 1/(N+h)) / cos^2 L = a e^2 / (W^3 (M+h) (N+h))               (W3)

(W2) is the transport rate written with the ellipsoid's curvature tensor: along north
``1/(M+h)``, along east ``1/(N+h)``; ``z_h = (z_x, z_y, 0)`` is ``cos L`` times the
north direction, so ``k (z_h . v) z_h`` adds the meridian's extra curvature without
naming north. The position is the frame itself: ``q_ew(k) = q_ew(k-1) exp(omega_ew_w
dt)`` with the mean velocity of the interval (the trapezoid of S10-S11), and ``h`` as
S12 (``vertical: hold`` sets ``h = height_ref_m``, ``v_U = 0``).

Unlike the geodetic kernel (the Earth model at the position of k-1, bit-identical to the
paper figures), the Earth model here is taken at mid-interval: the Earth's axis in w
moves as ``dz_w/dt = -omega_ew_w x z_w``, so at the middle of sample k

    z_w(k-1/2) = z_w(t_g) + (t_{k-1/2} - t_g) dz_w/dt                          (W4)

from the Earth model of the sample's *group* (W7): the time axis is cut into groups of
:data:`EARTH_GROUP_NS` (100 ms, anchored at multiples of it, so any chunking gives the same
groups); at a group's first sample ``z_w`` of the current frame is carried to the group's
middle ``t_g`` with ``omega_ew_w`` of the last position update (the mean velocity of the
two samples before; from ``v`` at the first sample of a run), and the radii ``M, N``,
normal gravity's ``g0, c1`` (``rins_common.earth.gravity_parts_s``) and W3's ``a e^2 /
W^3`` are evaluated there, with ``sin L = z_w[2] / |z_w|`` (the up axis of w is the
ellipsoid's normal: no latitude angle). Each sample adds its height (``M + h``, the
free-air terms). Over 100 ms at 15 kn the latitude moves 6e-8 rad: the radii change by
1e-10 of themselves and gravity by 3e-9 m/s^2, linearly, so taking them at the group's
middle leaves a zero-mean residual (1e-10 m/s of velocity); ``z_w`` itself is exact to
``|d omega / dt| (50 ms)^2`` (1e-11 rad in a turn). The sample's rotations use the series
of :func:`rins_common.rotation.qrotvec_series_s`.

Turn boundaries (W5): the two-sample coning and sculling terms estimate the rate's
change from the previous increment; where the gimbal starts or stops a turn its rate
steps, and on a moving vehicle the step times the sea-state rate gives a false coning
of ``|dr| |w T| / 12`` per boundary (9e-8 rad at 100 Hz for a 0.05 rad/s roll). With the
gimbal's rotation over each sample from the encoders, ``r_k``, the previous increments
are taken as the block would have measured them turning as it does now, with the rate
step ``d = r_k - r_{k-1}``:

    dtheta_{k-1} <- r_k + (I + [d x] / 2) (dtheta_{k-1} - r_{k-1}),
    dv_{k-1}     <- (I + [d x] / 2) dv_{k-1}                                    (W5)

(:func:`gimbal_step_s`; the geodetic kernel's S4a): the gimbal's part replaced, the rest
turned by half the step (the mid-sample attitude offset of a block turning at the new
rate), unchanged within a turn or a stop. Exact to second order at both boundaries: the
plain replacement ``dtheta_{k-1} - r_{k-1} + r_k`` left ``(W_g T)^2 w_perp T / 24`` per
turn start (the Earth rate or the sea-state rate ``w_perp`` across the turn axis, the
gimbal rate ``W_g``): 131 m -> 28 m of error-free floor in 2 h at 1 Hz, 0.11 m -> 6 mm at
10 Hz. What is left is third order, ``(W_g T)^3`` (docs/navigation.md).

Factored gimbal (W6): on a ship the block turns at the gimbal rate ``W_g`` while the
vehicle rolls, so the vehicle's rate turns in block axes, which the two-sample coning
term follows only to third order: a residual ``~ (W_g T) (jerk) T^3`` per sample that the
turn boundaries leave at random phases of the sea (0.081 m of ``ideal-transit`` floor in
24 h at 100 Hz, a factor 8 per halving of T). With ``r_k`` from the encoders the attitude
update factors the gimbal out, ``C_b(k-1)b(k) = exp(theta'_k) exp(r_k)``, ``theta'_k`` the
vehicle's rotation over the sample in b(k-1) axes (:func:`factored_rotation_s`):

    e = dtheta_k - r_k
    theta'_k = e + r x e / 2 + r x (r x e) / 12                    (exact, constant rate)
               + r x (theta'_k - theta'_{k-1}) / 12 + r x (theta'_k - 2 theta'_{k-1} + theta'_{k-2}) / 24
    phi'_k = theta'_k + theta'_{k-1} x theta'_k / 12,   q_wb(k) = exp(-zeta) q_wb(k-1) exp(phi'_k) exp(r_k)

with the previous rotations turned into b(k-1) axes by ``exp(-r_{k-1})``; the two
difference terms are the vehicle rate's change and jerk as the turning block integrates
them (``e = theta' - r x theta' / 2 - r x alpha T^2 / 12 - r x j T^3 / 24`` for
``w = w0 + alpha s + j s^2 / 2``). It is the vehicle's own two-sample coning, in the
vehicle's axes, and the gimbal's rotation exactly: ``ideal-transit`` 24 h 1.2 mm,
``polar-transit`` 12 h 0.75 mm. The velocity update (S6-S7 with W5) is unchanged. Assumes
a constant gimbal rate within a sample (true of the schedule's pieces, which start on
sample stamps; a sample with a partial turn or an acceleration ramp is approximated).

External height reference (``vertical: hold`` with ``height_reference: external``): the
vertical channel runs free-inertially (S12) but is held to a measured height ``h_ref``
(one reading per sample, ``href``; NaN: none, the loop coasts) by a third-order loop,
the classic baro/depth-aided vertical channel, after each update:

    e = h - h_ref(k)                                                            (H1)
    h <- h - k1 e dt,   v_U <- v_U - k2 e dt,   a_U <- a_U + k3 e dt             (H2)
    v_U(k) = v_U(k-1) + ... - a_U dt     (S9's vertical row, less the estimate)  (H3)

with ``a_U`` the estimated vertical-acceleration error (a vertical accelerometer bias)
and ``k1, k2, k3 = 3/tau, 3/tau^2, 1/tau^3`` (``ins.height_reference_tau_s``, default
100 s): the error dynamics ``s^3 + k1 s^2 + (k2 - 2g/R) s + k3`` have a triple pole at
``-1/tau`` (the gravity gradient ``2g/R = 3.1e-6 s^-2`` moves it by 1 % at 100 s). The
vertical velocity thus follows the heave from the accelerometers, and the Coriolis term
``2 W cos L v_U`` that ``height_reference: site`` (``v_U = 0``) misses is in. A constant
vertical acceleration error leaves no steady velocity error (the third state); white
reading noise ``sigma`` reaches the velocity filtered by the loop, about
``sigma sqrt(dt / tau^3)`` (5e-6 m/s for 0.05 m at 100 Hz): negligible through Coriolis.

On a moving vehicle the k-1 evaluation is first order in dt: the Earth rate in w
changes at ``W v / R`` (9e-11 rad/s^2 at 15 kn), so the frame's rotation lags by
``(d omega / dt) dt / 2`` per second, a tilt drift of 4e-13 rad/s at 100 Hz: 7 mm of
position error in an hour of a northbound transit; (W4) makes it second order.

Outputs are the geodetic position from the up axis of ``w`` in ECEF, and the ENU
velocity and attitude through the wander angle ``alpha``, ``C_n_w = Rz(alpha)`` with
``x_w = cos(alpha) E + sin(alpha) N``: defined everywhere but at the pole itself, where
ENU is. The start is ``w = ENU`` (``alpha = 0``).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rins_common import earth
from rins_common.earth import E2, OMEGA_IE, A, gravity_at_height_s, gravity_parts_s, radii_of_sin_s
from rins_common.jit import njit
from rins_common.rotation import dcm_to_quat, qmul_s, qnormalize_s, qrotate_s, qrotvec_series_s

#: The state the wander kernel carries between calls (a record array of length 1).
CARRIED_WANDER = np.dtype([
    ("rot_e_w", np.float64, (4,)),      # q_ew: wander frame -> ECEF (the position)
    ("height_m", np.float64),
    ("vel_w", np.float64, (3,)),        # velocity over the Earth, w axes [m/s]
    ("rot_w_b", np.float64, (4,)),      # q_wb
    ("prev_dtheta", np.float64, (3,)),
    ("prev_dv", np.float64, (3,)),
    ("prev_gimbal", np.float64, (3,)),  # the previous sample's gimbal rotation (W5) [rad]
    ("has_prev", np.bool_),
    ("height_accel", np.float64),       # the height loop's vertical-acceleration estimate (H2)
    ("prev_theta_v", np.float64, (2, 3)),  # the vehicle's rotations of the last two samples
    ("n_theta_v", np.int64),            # in block axes (W6), and how many there are
    ("prev_transport", np.float64, (3,)),  # omega_ew_w of the last position update (W4)
    ("has_transport", np.bool_),
    ("has_earth", np.bool_),            # the Earth model below is valid (W7)
    ("earth_group", np.int64),          # its group: t_ns // EARTH_GROUP_NS
    ("earth_t_mid_ns", np.int64),       # its middle [ns]
    ("earth_z", np.float64, (3,)),      # z_w there, and its rate [1/s]
    ("earth_zdot", np.float64, (3,)),
    ("earth_par", np.float64, (5,)),    # M, N [m], g0 [m/s^2], c1 [1/m], a e^2 / W^3 [m]
], align=True)

#: Span of one evaluation of the wander kernel's Earth model (W7) [ns]: groups anchored at
#: multiples of it (chunk invariant), the model at each group's middle.
EARTH_GROUP_NS: int = 100_000_000


def carried_from_geodetic(lat_rad: float, lon_rad: float, height_m: float, vel_n: NDArray,
                          rot_n_b: NDArray) -> NDArray:
    """The wander state (record array of 1) at a geodetic state, with ``w = ENU``."""
    st = np.zeros(1, dtype=CARRIED_WANDER)
    st["rot_e_w"] = dcm_to_quat(earth.dcm_earth_n(lat_rad, lon_rad))
    st["height_m"] = height_m
    st["vel_w"] = vel_n
    q = np.asarray(rot_n_b, dtype=float)
    st["rot_w_b"] = q / np.linalg.norm(q)
    return st


@njit
def _to_geodetic(qe, h, v, q, out_geo, out_vel, out_q):
    """Geodetic position, ENU velocity and ``rot_n_b`` of a wander state (module doc)."""
    up = np.empty(3)
    xw = np.empty(3)
    qrotate_s(qe, 0.0, 0.0, 1.0, up)
    qrotate_s(qe, 1.0, 0.0, 0.0, xw)
    lat = np.arctan2(up[2], np.sqrt(up[0] * up[0] + up[1] * up[1]))
    lon = np.arctan2(up[1], up[0])
    so = np.sin(lon)
    co = np.cos(lon)
    sl = np.sin(lat)
    # x_w = cos(alpha) E + sin(alpha) N
    ca = -so * xw[0] + co * xw[1]
    sa = -sl * co * xw[0] - sl * so * xw[1] + np.cos(lat) * xw[2]
    alpha = np.arctan2(sa, ca)
    out_geo[0] = lat
    out_geo[1] = lon
    out_geo[2] = h
    c = np.cos(alpha)
    s = np.sin(alpha)
    out_vel[0] = c * v[0] - s * v[1]
    out_vel[1] = s * v[0] + c * v[1]
    out_vel[2] = v[2]
    qa = np.empty(4)
    qa[0] = 0.0
    qa[1] = 0.0
    qa[2] = np.sin(0.5 * alpha)
    qa[3] = np.cos(0.5 * alpha)
    qmul_s(qa, q, out_q)


#: Largest change of the gimbal's rotation over a sample, relative to that rotation, that
#: counts as smooth motion rather than a rate step (W5/S4a): a step from a stop is 1, the
#: last part of a boundary spread over two samples its fraction; a two-axis continuous
#: turn changes by (inner rate x sample interval), 0.002 at 100 Hz, 0.02 at 10 Hz.
GIMBAL_STEP_RATIO: float = 0.1


@njit
def gimbal_step_s(p0, p1, p2, u0, u1, u2, g0, g1, g2, r0, r1, r2):
    """The previous increments as if the gimbal had turned as it does now (W5).

    ``p`` = dtheta_{k-1}, ``u`` = dv_{k-1} (block axes), ``g`` = r_{k-1} and ``r`` = r_k
    the gimbal's rotations over samples k-1 and k; returns ``(p', u')`` (six floats)::

        p' = r_k + (I + [d x] / 2) (dtheta_{k-1} - r_{k-1}),  u' = (I + [d x] / 2) dv_{k-1}

    with the rate step ``d = r_k - r_{k-1}``: the gimbal's part of the increment
    replaced, the rest (Earth rate, vehicle rate, specific force) turned by half the
    step, as a block turning at the new rate would have seen it over k-1 (mid-sample).
    Within a turn or a stop ``d = 0``: the increments are returned unchanged. So are they
    where the gimbal's rotation changes smoothly (``|d| <= GIMBAL_STEP_RATIO *
    max(|r_k|, |r_{k-1}|)``: a two-axis continuous turn, an acceleration ramp): there the
    change is genuine coning of the block, which the two-sample terms must keep
    (removing it cost 31 m in 10 min on ``dual-continuous``); only a step is removed.
    """
    d0, d1, d2 = r0 - g0, r1 - g1, r2 - g2
    dd = d0 * d0 + d1 * d1 + d2 * d2
    rr = max(r0 * r0 + r1 * r1 + r2 * r2, g0 * g0 + g1 * g1 + g2 * g2)
    if dd == 0.0 or dd <= GIMBAL_STEP_RATIO * GIMBAL_STEP_RATIO * rr:
        return p0, p1, p2, u0, u1, u2
    e0, e1, e2 = p0 - g0, p1 - g1, p2 - g2
    q0 = r0 + e0 + 0.5 * (d1 * e2 - d2 * e1)
    q1 = r1 + e1 + 0.5 * (d2 * e0 - d0 * e2)
    q2 = r2 + e2 + 0.5 * (d0 * e1 - d1 * e0)
    v0 = u0 + 0.5 * (d1 * u2 - d2 * u1)
    v1 = u1 + 0.5 * (d2 * u0 - d0 * u2)
    v2 = u2 + 0.5 * (d0 * u1 - d1 * u0)
    return q0, q1, q2, v0, v1, v2


@njit
def _rot_back(r0, r1, r2, v):
    """``exp(-[r x]) v`` to second order in ``r`` (|r| <= 0.02 rad: 1e-6 * |r|^3 / 6
    relative left), as three floats (scalars: no array per sample in the hot loop)."""
    c0 = r1 * v[2] - r2 * v[1]
    c1 = r2 * v[0] - r0 * v[2]
    c2 = r0 * v[1] - r1 * v[0]
    return (v[0] - c0 + 0.5 * (r1 * c2 - r2 * c1), v[1] - c1 + 0.5 * (r2 * c0 - r0 * c2),
            v[2] - c2 + 0.5 * (r0 * c1 - r1 * c0))


@njit
def factored_rotation_s(a0, a1, a2, r0, r1, r2, g0, g1, g2, hist, n_hist, out):
    """The vehicle's rotation over sample k in block axes, gimbal factored out (W6).

    ``a`` = dtheta_k, ``r`` = r_k, ``g`` = r_{k-1} (block axes); ``hist`` (2, 3): the
    vehicle rotations of samples k-1 and k-2 (``theta'``, in the axes of b(k-2) and b(k-2)),
    ``n_hist`` how many of them exist. Writes ``phi'`` (with the vehicle's two-sample
    coning) to ``out`` (3,), updates ``hist`` in place and returns the new count. The
    attitude update is then ``q_nb <- q_nb exp(phi') exp(r_k)``.
    """
    p0 = p1 = p2 = 0.0
    if r0 == 0.0 and r1 == 0.0 and r2 == 0.0 and g0 == 0.0 and g1 == 0.0 and g2 == 0.0:
        # the gimbal at rest over both samples (most of them): every gimbal term below is
        # an exact zero, so theta' is the increment and this the plain two-sample coning
        t0, t1, t2 = a0, a1, a2
        if n_hist >= 1:
            p0, p1, p2 = hist[0, 0], hist[0, 1], hist[0, 2]
    else:
        e0, e1, e2 = a0 - r0, a1 - r1, a2 - r2
        # theta' = e + r x e / 2 + r x (r x e) / 12 (exact for a constant vehicle rate)
        c0 = r1 * e2 - r2 * e1
        c1 = r2 * e0 - r0 * e2
        c2 = r0 * e1 - r1 * e0
        t0 = e0 + 0.5 * c0 + (r1 * c2 - r2 * c1) / 12.0
        t1 = e1 + 0.5 * c1 + (r2 * c0 - r0 * c2) / 12.0
        t2 = e2 + 0.5 * c2 + (r0 * c1 - r1 * c0) / 12.0
        if n_hist >= 1:
            p0, p1, p2 = _rot_back(g0, g1, g2, hist[0])   # theta'_{k-1} in b(k-1) axes
            d0, d1, d2 = (t0 - p0) / 12.0, (t1 - p1) / 12.0, (t2 - p2) / 12.0
            if n_hist >= 2:
                q0, q1, q2 = _rot_back(g0, g1, g2, hist[1])   # theta'_{k-2} in b(k-1) axes
                d0 += (t0 - 2.0 * p0 + q0) / 24.0
                d1 += (t1 - 2.0 * p1 + q1) / 24.0
                d2 += (t2 - 2.0 * p2 + q2) / 24.0
            # the vehicle rate's change (alpha T^2, jerk T^3) seen by the turning block
            t0 += r1 * d2 - r2 * d1
            t1 += r2 * d0 - r0 * d2
            t2 += r0 * d1 - r1 * d0
    if n_hist >= 1:
        out[0] = t0 + (p1 * t2 - p2 * t1) / 12.0
        out[1] = t1 + (p2 * t0 - p0 * t2) / 12.0
        out[2] = t2 + (p0 * t1 - p1 * t0) / 12.0
        hist[1, 0], hist[1, 1], hist[1, 2] = p0, p1, p2
    else:
        out[0], out[1], out[2] = t0, t1, t2
    hist[0, 0], hist[0, 1], hist[0, 2] = t0, t1, t2
    return min(n_hist + 1, 2)


@njit
def _curvature_k(z2, rm_h, rn_h):
    """``k`` of (W3) for the Earth's axis' up component ``z2`` (sin L)."""
    w2 = 1.0 - E2 * z2 * z2
    return A * E2 / (w2 * np.sqrt(w2) * rm_h * rn_h)


@njit
def _transport(z0, z1, z2, rm_h, rn_h, vx, vy, out):
    """omega_ew_w (W2, W3) for the Earth's axis ``z`` in w and the velocity (vx, vy)."""
    _transport_k(z0, z1, _curvature_k(z2, rm_h, rn_h), 1.0 / rn_h, vx, vy, out)


@njit
def _transport_k(z0, z1, k, inv_rn, vx, vy, out):
    """:func:`_transport` with (W3)'s ``k`` and ``1 / (N + h)`` given (one evaluation
    serves both of a sample's transport rates)."""
    zv = z0 * vx + z1 * vy
    kx = vx * inv_rn + k * zv * z0
    ky = vy * inv_rn + k * zv * z1
    out[0] = -ky
    out[1] = kx
    out[2] = 0.0


@njit
def _earth_group(qe, h, vx, vy, has_tr, tr_prev, tau, ez, ez_dot):
    """The Earth model of a group (W7): ``z_w`` now (the frame ``qe`` at the group's first
    sample start), its rate ``-omega_ew_w x z_w`` (the last position update's transport,
    or from ``v`` at the first sample), ``ez`` = ``z_w`` at the group's middle ``tau`` [s]
    ahead and ``ez_dot``; returns ``(M, N, g0, c1, a e^2 / W^3)`` there."""
    qc = np.empty(4)
    rv = np.empty(3)
    tr = np.empty(3)
    qc[0], qc[1], qc[2], qc[3] = -qe[0], -qe[1], -qe[2], qe[3]
    qrotate_s(qc, 0.0, 0.0, 1.0, rv)
    if has_tr:
        tr[0], tr[1], tr[2] = tr_prev[0], tr_prev[1], tr_prev[2]
    else:
        sl = rv[2] / np.sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2])
        rm_h, rn_h = radii_of_sin_s(sl, h)
        _transport(rv[0], rv[1], rv[2], rm_h, rn_h, vx, vy, tr)
    ez_dot[0] = -(tr[1] * rv[2] - tr[2] * rv[1])
    ez_dot[1] = -(tr[2] * rv[0] - tr[0] * rv[2])
    ez_dot[2] = -(tr[0] * rv[1] - tr[1] * rv[0])
    for i in range(3):
        ez[i] = rv[i] + tau * ez_dot[i]
    # the up axis of w is the ellipsoid's normal: sin L is z_w's up part over its length
    sl = ez[2] / np.sqrt(ez[0] * ez[0] + ez[1] * ez[1] + ez[2] * ez[2])
    m, n = radii_of_sin_s(sl, 0.0)
    g0, c1 = gravity_parts_s(sl * sl)
    w2 = 1.0 - E2 * ez[2] * ez[2]
    return m, n, g0, c1, A * E2 / (w2 * np.sqrt(w2))


@njit
def wander_kernel(t_ns, dth, dv, out_t, settings, carried, out, gimbal, href):
    """Sequential wander-azimuth strapdown over N samples (module doc); the arguments and
    the return value are those of :func:`rins_ins.strapdown._kernel` (``carried`` is a
    :data:`CARRIED_WANDER` record array; ``out`` gets geodetic/ENU outputs), plus
    ``gimbal`` (N, 3): the gimbal's rotation over each sample in block axes from the
    encoders (W5), or (0, 3) without; and ``href`` (N,): the external height reference at
    the sample stamps (H1-H3; NaN: no reading), or (0,) without (then the height is held
    at ``height_ref_m``, as ``height_reference: site``)."""
    st = carried[0]
    use_ref = settings[0]["external_height"] and href.shape[0] == dth.shape[0]
    hold = settings[0]["hold_height"] or (settings[0]["external_height"] and not use_ref)
    h_ref = settings[0]["height_ref_m"]
    k1, k2, k3 = settings[0]["height_gains"][0], settings[0]["height_gains"][1], \
        settings[0]["height_gains"][2]
    acc_est = st["height_accel"]
    n = dth.shape[0]
    n_out = out_t.shape[0]
    m = 0
    qe = np.empty(4)
    qe[:] = st["rot_e_w"]
    q = np.empty(4)
    q[:] = st["rot_w_b"]
    h = st["height_m"]
    vel = st["vel_w"]
    vx, vy, vz = vel[0], vel[1], vel[2]
    pdth = st["prev_dtheta"]
    p0, p1, p2 = pdth[0], pdth[1], pdth[2]
    pdv = st["prev_dv"]
    u0, u1, u2 = pdv[0], pdv[1], pdv[2]
    has_prev = st["has_prev"]
    pg = st["prev_gimbal"]
    g0, g1, g2 = pg[0], pg[1], pg[2]
    use_gimbal = gimbal.shape[0] == n
    th_hist = np.empty((2, 3))
    th_hist[:, :] = st["prev_theta_v"]
    n_th = st["n_theta_v"]
    phv = np.empty(3)
    qa = np.empty(4)
    qb = np.empty(4)
    qt = np.empty(4)
    rv = np.empty(3)
    zw = np.empty(3)
    tr = np.empty(3)
    qc = np.empty(4)
    tr_prev = np.empty(3)
    tr_prev[:] = st["prev_transport"]
    has_tr = st["has_transport"]
    has_earth = st["has_earth"]
    e_grp = st["earth_group"]
    e_tmid = st["earth_t_mid_ns"]
    ez = np.empty(3)
    ez[:] = st["earth_z"]
    ez_dot = np.empty(3)
    ez_dot[:] = st["earth_zdot"]
    ep = st["earth_par"]
    e_m, e_n, e_g0, e_c1, e_kc = ep[0], ep[1], ep[2], ep[3], ep[4]
    qe_old = np.empty(4)
    q_old = np.empty(4)
    geo = np.empty(3)
    geo_old = np.empty(3)
    vn_old = np.empty(3)
    qn_old = np.empty(4)
    while m < n_out and out_t[m] <= t_ns[0]:
        m += 1
    n_written = 0
    for k in range(n):
        dt = (t_ns[k + 1] - t_ns[k]) * 1e-9
        a0, a1, a2 = dth[k, 0], dth[k, 1], dth[k, 2]
        b0, b1, b2 = dv[k, 0], dv[k, 1], dv[k, 2]
        # Earth model (W4, W7): once per group of EARTH_GROUP_NS, at its middle; z_w at
        # each sample's middle carried linearly from there
        grp = t_ns[k] // EARTH_GROUP_NS
        if not has_earth or grp != e_grp:
            has_earth = True
            e_grp = grp
            e_tmid = grp * EARTH_GROUP_NS + EARTH_GROUP_NS // 2
            e_m, e_n, e_g0, e_c1, e_kc = _earth_group(qe, h, vx, vy, has_tr, tr_prev,
                                                      (e_tmid - t_ns[k]) * 1e-9, ez, ez_dot)
        tau = ((t_ns[k] - e_tmid) + (t_ns[k + 1] - e_tmid)) * 0.5e-9
        zw[0] = ez[0] + tau * ez_dot[0]
        zw[1] = ez[1] + tau * ez_dot[1]
        zw[2] = ez[2] + tau * ez_dot[2]
        rm_h = e_m + h
        rn_h = e_n + h
        g = gravity_at_height_s(e_g0, e_c1, h)
        wie0, wie1, wie2 = OMEGA_IE * zw[0], OMEGA_IE * zw[1], OMEGA_IE * zw[2]
        inv_rn = 1.0 / rn_h
        k_w = e_kc * inv_rn / rm_h
        _transport_k(zw[0], zw[1], k_w, inv_rn, vx, vy, tr)
        wen0, wen1 = tr[0], tr[1]
        z0 = (wie0 + wen0) * dt
        z1 = (wie1 + wen1) * dt
        z2 = wie2 * dt
        # specific-force increment in b(k-1) (S6, S7) and coning (S4)
        c0 = a1 * b2 - a2 * b1
        c1 = a2 * b0 - a0 * b2
        c2 = a0 * b1 - a1 * b0
        s0 = b0 + 0.5 * c0 + (a1 * c2 - a2 * c1) / 6.0
        s1 = b1 + 0.5 * c1 + (a2 * c0 - a0 * c2) / 6.0
        s2 = b2 + 0.5 * c2 + (a0 * c1 - a1 * c0) / 6.0
        ph0, ph1, ph2 = a0, a1, a2
        if use_gimbal:
            # (W6) the attitude with the gimbal's rotation factored out
            r0, r1, r2 = gimbal[k, 0], gimbal[k, 1], gimbal[k, 2]
            n_th = factored_rotation_s(a0, a1, a2, r0, r1, r2, g0, g1, g2, th_hist, n_th,
                                       phv)
            # (W5) the previous increments as if the gimbal had turned as it does now
            p0, p1, p2, u0, u1, u2 = gimbal_step_s(p0, p1, p2, u0, u1, u2, g0, g1, g2,
                                                   r0, r1, r2)
            g0, g1, g2 = r0, r1, r2
        if has_prev:
            s0 += ((p1 * b2 - p2 * b1) + (u1 * a2 - u2 * a1)) / 12.0
            s1 += ((p2 * b0 - p0 * b2) + (u2 * a0 - u0 * a2)) / 12.0
            s2 += ((p0 * b1 - p1 * b0) + (u0 * a1 - u1 * a0)) / 12.0
            ph0 += (p1 * a2 - p2 * a1) / 12.0
            ph1 += (p2 * a0 - p0 * a2) / 12.0
            ph2 += (p0 * a1 - p1 * a0) / 12.0
        qrotate_s(q, s0, s1, s2, rv)
        f0 = rv[0] - 0.5 * (z1 * rv[2] - z2 * rv[1])
        f1 = rv[1] - 0.5 * (z2 * rv[0] - z0 * rv[2])
        f2 = rv[2] - 0.5 * (z0 * rv[1] - z1 * rv[0])
        # Coriolis and gravity (S9): (2 omega_ie + omega_ew) x v
        w0 = 2.0 * wie0 + wen0
        w1 = 2.0 * wie1 + wen1
        w2 = 2.0 * wie2
        vx1 = vx + f0 - (w1 * vz - w2 * vy) * dt
        vy1 = vy + f1 - (w2 * vx - w0 * vz) * dt
        vz1 = vz + f2 - (w0 * vy - w1 * vx) * dt - g * dt - acc_est * dt
        # attitude (S5; W6: q exp(phi') exp(r))
        if use_gimbal:
            qrotvec_series_s(phv[0], phv[1], phv[2], qa)
            if r0 == 0.0 and r1 == 0.0 and r2 == 0.0:
                qmul_s(q, qa, qt)           # exp(0) = 1: the same product, to the bit
            else:
                qmul_s(q, qa, qc)
                qrotvec_series_s(r0, r1, r2, qa)
                qmul_s(qc, qa, qt)
        else:
            qrotvec_series_s(ph0, ph1, ph2, qa)
            qmul_s(q, qa, qt)
        qrotvec_series_s(-z0, -z1, -z2, qb)
        for i in range(4):
            qe_old[i] = qe[i]
            q_old[i] = q[i]
        h_old = h
        vx_old, vy_old, vz_old = vx, vy, vz
        qmul_s(qb, qt, q)
        qnormalize_s(q)
        if hold:
            vz1 = 0.0
        # position: the frame turns at omega_ew of the mean velocity (S10-S11)
        _transport_k(zw[0], zw[1], k_w, inv_rn, 0.5 * (vx + vx1), 0.5 * (vy + vy1), tr)
        tr_prev[0], tr_prev[1], tr_prev[2] = tr[0], tr[1], tr[2]
        has_tr = True
        qrotvec_series_s(tr[0] * dt, tr[1] * dt, 0.0, qa)
        qmul_s(qe_old, qa, qe)
        qnormalize_s(qe)
        if hold:
            h = h_ref
        else:
            h = h_old + 0.5 * (vz_old + vz1) * dt
            if use_ref and not np.isnan(href[k]):
                # the external height reference's loop (H2)
                e = h - href[k]
                h -= k1 * e * dt
                vz1 -= k2 * e * dt
                acc_est += k3 * e * dt
        vx, vy, vz = vx1, vy1, vz1
        p0, p1, p2 = a0, a1, a2
        u0, u1, u2 = b0, b1, b2
        has_prev = True
        t_end = t_ns[k + 1]
        while m < n_out and out_t[m] <= t_end:
            o = out[n_written]
            o_vel = o["vel_n"]
            o_q = o["rot_n_b"]
            rv[0], rv[1], rv[2] = vx, vy, vz
            _to_geodetic(qe, h, rv, q, geo, o_vel, o_q)
            if out_t[m] == t_end:
                o["frac"] = 1.0
            else:
                # blend the states at both ends (normalised quaternions), then convert
                fr = (out_t[m] - t_ns[k]) / (t_end - t_ns[k])
                for i in range(4):
                    qt[i] = (1.0 - fr) * qe_old[i] + fr * qe[i]
                    qb[i] = (1.0 - fr) * q_old[i] + fr * q[i]
                qnormalize_s(qt)
                qnormalize_s(qb)
                rv[0] = vx_old + fr * (vx - vx_old)
                rv[1] = vy_old + fr * (vy - vy_old)
                rv[2] = vz_old + fr * (vz - vz_old)
                _to_geodetic(qt, h_old + fr * (h - h_old), rv, qb, geo_old, vn_old, qn_old)
                for i in range(3):
                    geo[i] = geo_old[i]
                    o_vel[i] = vn_old[i]
                for i in range(4):
                    o_q[i] = qn_old[i]
                o["frac"] = fr
            o["lat_rad"] = geo[0]
            o["lon_rad"] = geo[1]
            o["height_m"] = geo[2]
            o["sample"] = k
            n_written += 1
            m += 1
    st["rot_e_w"][:] = qe
    st["rot_w_b"][:] = q
    st["height_m"] = h
    vel[0], vel[1], vel[2] = vx, vy, vz
    pdth[0], pdth[1], pdth[2] = p0, p1, p2
    pdv[0], pdv[1], pdv[2] = u0, u1, u2
    pg[0], pg[1], pg[2] = g0, g1, g2
    st["has_prev"] = has_prev
    st["height_accel"] = acc_est
    st["prev_theta_v"][:, :] = th_hist
    st["n_theta_v"] = n_th
    st["prev_transport"][:] = tr_prev
    st["has_transport"] = has_tr
    st["has_earth"] = has_earth
    st["earth_group"] = e_grp
    st["earth_t_mid_ns"] = e_tmid
    st["earth_z"][:] = ez
    st["earth_zdot"][:] = ez_dot
    ep[0], ep[1], ep[2], ep[3], ep[4] = e_m, e_n, e_g0, e_c1, e_kc
    return n_written


def geodetic_state(carried: NDArray) -> tuple[float, float, float, NDArray, NDArray]:
    """``(lat_rad, lon_rad, height_m, vel_n (3,), rot_n_b (4,))`` of a wander state."""
    st = carried[0]
    geo, vel, q = np.empty(3), np.empty(3), np.empty(4)
    _to_geodetic(st["rot_e_w"].copy(), float(st["height_m"]), st["vel_w"].copy(),
                 st["rot_w_b"].copy(), geo, vel, q)
    return float(geo[0]), float(geo[1]), float(geo[2]), vel, q


__all__ = ["CARRIED_WANDER", "wander_kernel", "carried_from_geodetic", "geodetic_state"]
