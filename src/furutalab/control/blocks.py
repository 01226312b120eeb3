"""The compiled blocks of built-in controllers and the function that runs them (numba, cached).

A controller program is a sequence of blocks; each has a parameter vector, a state vector, named signals and
access to a small register file shared by the blocks of one controller. :func:`controller_step` runs them in
order for one sample. The Python side (:mod:`furutalab.control.controllers`) builds the programs from designs.
"""

from __future__ import annotations

import numpy as np

from furutalab._jit import inline_kernel, kernel

# Register file shared by the blocks of one controller.
# REG_U: torque command being built; REG_UAPP: the final (software-saturated) command of the last
# sample; REG_VEL: the arm-rate estimate of the balance law (for friction compensation); REG_Y0..: the
# working measurement the blocks read, the last slots of the register file: [theta, phi, theta_dot, phi_dot]
# for the pendulum (a front-end filter may overwrite it with filtered angles and velocity estimates), or all
# p outputs of a general system (the register file then has REG_Y0 + p slots, see n_registers).
REG_U, REG_T, REG_UAPP, REG_VEL, REG_DHAT = 0, 1, 2, 3, 4
# swing-up supervisor: mode (0 swing-up, 1 balance), the swing-up torque, a one-sample request to re-seed
# the balance law at the catch, and the DOB suppression (1 = off, faded to 0 after the catch)
REG_MODE, REG_USW, REG_RESEED, REG_DOB_OFF = 10, 11, 12, 13
REG_Y0 = 14
#: size of the register file of a pendulum controller (four working-measurement slots)
N_REG = REG_Y0 + 4


def n_registers(n_measurements: int) -> int:
    """Size of the register file of a controller that reads ``n_measurements`` outputs."""
    return REG_Y0 + max(4, int(n_measurements))


BLK_STATE_FB, BLK_SAT, BLK_OFSMC, BLK_DOB, BLK_FC, BLK_LPF, BLK_SWING, BLK_SELECT = 1, 2, 3, 4, 5, 6, 7, 8
BLK_TABLE, BLK_VEL_PI = 9, 10

# Header of the OFSMC block's parameter vector (then the matrices, row-major, see build_ofsmc).
OF_M, OF_P, OF_NW, OF_EXT, OF_DT, OF_RHO0, OF_RHOK1, OF_DELTA, OF_ZLIM, OF_START, OF_ZDELAY, OF_VEL = range(12)
OF_HEADER = 12


# --------------------------------------------------------------------------------------------- blocks
@kernel
def _blk_state_fb(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """``u += -K (y - y_ref) - k_prev u_prev``; par = [ny, K(ny), y_ref(ny), k_prev]; state = [u_prev].

    ``u_prev`` is this block's own previous output (the outer-loop command), the extra state of a
    delay-augmented design; ``k_prev = 0`` without delay. Signal: u_fb.
    """
    ny = int(par[p0])
    if reg[REG_RESEED] > 0.5:
        st[s0] = reg[REG_UAPP]  # bumpless hand-over: the delayed command is the torque now on its way
    acc = -par[p0 + 1 + 2 * ny] * st[s0]
    for i in range(ny):
        acc -= par[p0 + 1 + i] * (y[i] - par[p0 + 1 + ny + i])
    st[s0] = acc
    sig[g0] = acc
    reg[REG_U] += acc
    if ny >= 3:
        reg[REG_VEL] = y[2]


@kernel
def _blk_sat(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Software torque limit: ``u = clip(u, -lim, lim)``; par = [lim]; signal: u_sat."""
    lim = par[p0]
    u = min(max(reg[REG_U], -lim), lim)
    reg[REG_U] = u
    reg[REG_UAPP] = u
    sig[g0] = u


@kernel
def _blk_ofsmc(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Compensator-based OFSMC in measured coordinates (docs/ofsmc.md).

    Per sample: read y_k; advance the compensator w from t_k-1 to t_k (first-order hold on measured
    channels, zero-order hold on the integrator channel); compute v = u_L + u_n; with dynamic extension
    output the held torque zeta_k and set zeta_k+1 = sat(zeta_k + dt v). Signals: s, zeta, u_L, u_n
    (m each). State: [w (nw), y_prev (pa), zeta (m), started (1), zeta_prev (m)], then scratch space
    [y_a (pa), w_new (nw), s (m), u_L (m), P s (m)] so that no array is allocated per sample.
    """
    m = int(par[p0 + OF_M])
    p = int(par[p0 + OF_P])
    nw = int(par[p0 + OF_NW])
    ext = par[p0 + OF_EXT] > 0.5
    dt = par[p0 + OF_DT]
    rho0 = par[p0 + OF_RHO0]
    rhok1 = par[p0 + OF_RHOK1]
    delta = par[p0 + OF_DELTA]
    zlim = par[p0 + OF_ZLIM]
    pa = p + m if ext else p
    o = p0 + OF_HEADER
    o_ad = o
    o_b0 = o_ad + nw * nw
    o_b1 = o_b0 + nw * pa
    o_w0 = o_b1 + nw * pa
    o_gw = o_w0 + nw * pa
    o_gy = o_gw + m * nw
    o_sw = o_gy + m * pa
    o_sy = o_sw + m * nw
    o_p = o_sy + m * pa
    o_li = o_p + m * m
    o_z0 = o_li + m * m
    o_vw = o_z0 + m * p
    o_vy = o_vw + nw
    s_w = s0
    s_yp = s_w + nw
    s_z = s_yp + pa
    s_flag = s_z + m
    s_zp = s_flag + 1
    zdelay = par[p0 + OF_ZDELAY] > 0.5
    scr = s_zp + m
    ya = st[scr : scr + pa]
    wn = st[scr + pa : scr + pa + nw]
    sv = st[scr + pa + nw : scr + pa + nw + m]
    uL = st[scr + pa + nw + m : scr + pa + nw + 2 * m]
    ps = st[scr + pa + nw + 2 * m : scr + pa + nw + 3 * m]
    for i in range(p):
        ya[i] = y[i]
    if reg[REG_RESEED] > 0.5 and ext:
        # hand-over from swing-up: zeta = the torque now commanded, w from the front end's state estimate
        o_wx = o_vy + pa
        for j in range(m):
            st[s_z + j] = min(max(reg[REG_UAPP], -zlim), zlim)
            st[s_zp + j] = st[s_z + j]
        for i in range(nw):
            acc = par[o_wx + i * (4 + m) + 4] * st[s_z]
            for j in range(4):
                acc += par[o_wx + i * (4 + m) + j] * y[j]
            st[s_w + i] = acc
        for i in range(p):
            st[s_yp + i] = y[i]
        for i in range(m):
            st[s_yp + p + i] = st[s_z + i]
        st[s_flag] = 2.0  # seeded: skip the warm start and this sample's compensator update
    if st[s_flag] > 1.5:
        for i in range(m if ext else 0):
            ya[p + i] = st[s_zp + i] if zdelay else st[s_z + i]
        st[s_flag] = 1.0
    elif st[s_flag] < 0.5:
        # warm start: zeta_0 (0, or on the surface s(0) = 0), then w_0 = W0 y_a,0
        if ext:
            for j in range(m):
                z = 0.0
                if par[p0 + OF_START] > 0.5:
                    for i in range(p):
                        z += par[o_z0 + j * p + i] * y[i]
                st[s_z + j] = min(max(z, -zlim), zlim)
                st[s_zp + j] = 0.0
        for i in range(m if ext else 0):
            ya[p + i] = st[s_zp + i] if zdelay else st[s_z + i]
        for i in range(nw):
            acc = 0.0
            for j in range(pa):
                acc += par[o_w0 + i * pa + j] * ya[j]
            st[s_w + i] = acc
        st[s_flag] = 1.0
    else:
        for i in range(m if ext else 0):
            ya[p + i] = st[s_zp + i] if zdelay else st[s_z + i]
        for i in range(nw):
            acc = 0.0
            for j in range(nw):
                acc += par[o_ad + i * nw + j] * st[s_w + j]
            for j in range(pa):
                acc += par[o_b0 + i * pa + j] * st[s_yp + j] + par[o_b1 + i * pa + j] * ya[j]
            wn[i] = acc
        for i in range(nw):
            st[s_w + i] = wn[i]
    for j in range(pa):
        st[s_yp + j] = ya[j]
    # sliding variable, linear part, unit vector
    nuL = 0.0
    for i in range(m):
        a = 0.0
        b = 0.0
        for j in range(nw):
            a += par[o_sw + i * nw + j] * st[s_w + j]
            b += par[o_gw + i * nw + j] * st[s_w + j]
        for j in range(pa):
            a += par[o_sy + i * pa + j] * ya[j]
            b += par[o_gy + i * pa + j] * ya[j]
        sv[i] = a
        uL[i] = b
        nuL += b * b
    nps = 0.0
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += par[o_p + i * m + j] * sv[j]
        ps[i] = acc
        nps += acc * acc
    nps = np.sqrt(nps)
    vel = 0.0
    for j in range(nw):
        vel += par[o_vw + j] * st[s_w + j]
    for j in range(pa):
        vel += par[o_vy + j] * ya[j]
    if par[p0 + OF_VEL] > 0.5:
        reg[REG_VEL] = vel
    rho = rho0 + rhok1 * np.sqrt(nuL)
    den = nps + delta
    for i in range(m):
        un = 0.0
        if den > 0.0 and rho > 0.0:
            for j in range(m):
                un -= par[o_li + i * m + j] * ps[j]
            un *= rho / den
        v = uL[i] + un
        sig[g0 + i] = sv[i]
        sig[g0 + 2 * m + i] = uL[i]
        sig[g0 + 3 * m + i] = un
        if ext:
            out = st[s_z + i]
            sig[g0 + m + i] = out
            st[s_zp + i] = out
            st[s_z + i] = min(max(out + dt * v, -zlim), zlim)
        else:
            out = v
            sig[g0 + m + i] = 0.0
        if i == 0:
            reg[REG_U] += out
        if m > 1:
            # every channel of a multi-input design is limited here (channel 0 also by the limit block)
            sig[g0 + 4 * m + i] = min(max(out, -zlim), zlim)


@kernel
def _blk_dob(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Disturbance observer (dob.py): d_hat = Q P_n^-1 [theta, phi] - Q u_app; u -= gain * d_hat.

    par = [ny, nu, delay, b_theta (ny+1), b_phi (ny+1), a_y (ny+1), b_u (nu+1), a_u (nu+1)]
    state = [z_y (ny), z_u (nu), started, u_mem, gain]; signal: d_hat.
    The torque path is fed the torque on the plant during the last period (the final command of the
    previous sample, or of the one before with a one-sample delay), then read: it is strictly proper.
    """
    ny = int(par[p0])
    nu = int(par[p0 + 1])
    delay = int(par[p0 + 2])
    o_bt = p0 + 3
    o_bp = o_bt + ny + 1
    o_ay = o_bp + ny + 1
    o_bu = o_ay + ny + 1
    o_au = o_bu + nu + 1
    zy = st[s0 : s0 + ny]
    zu = st[s0 + ny : s0 + ny + nu]
    i_flag = s0 + ny + nu
    i_mem = i_flag + 1
    i_gain = i_mem + 1
    th = y[0]
    ph = y[1]
    if st[i_flag] < 0.5:
        # angle paths at their DC steady state for the first measurement (their DC gain is 0)
        sb = 0.0
        sa = 0.0
        for j in range(ny + 1):
            sb += par[o_bt + j] * th + par[o_bp + j] * ph
            sa += par[o_ay + j]
        yss = sb / sa
        for i in range(ny):
            acc = 0.0
            for j in range(i + 1, ny + 1):
                acc += par[o_bt + j] * th + par[o_bp + j] * ph - par[o_ay + j] * yss
            zy[i] = acc
        for i in range(nu):
            zu[i] = 0.0
        st[i_flag] = 1.0
        st[i_mem] = 0.0
    else:
        u_prev = reg[REG_UAPP]
        u_plant = st[i_mem] if delay == 1 else u_prev
        st[i_mem] = u_prev
        # feed the torque of the last period into the torque path (output discarded: it was due then)
        xk = u_plant
        yk = par[o_bu] * xk + zu[0]
        for i in range(nu - 1):
            zu[i] = par[o_bu + i + 1] * xk - par[o_au + i + 1] * yk + zu[i + 1]
        zu[nu - 1] = par[o_bu + nu] * xk - par[o_au + nu] * yk
    qu = zu[0]
    # angle paths (common denominator), fed with y_k
    yy = par[o_bt] * th + par[o_bp] * ph + zy[0]
    for i in range(ny - 1):
        zy[i] = par[o_bt + i + 1] * th + par[o_bp + i + 1] * ph - par[o_ay + i + 1] * yy + zy[i + 1]
    zy[ny - 1] = par[o_bt + ny] * th + par[o_bp + ny] * ph - par[o_ay + ny] * yy
    dh = yy - qu
    sig[g0] = dh
    reg[REG_DHAT] = dh
    reg[REG_U] -= st[i_gain] * (1.0 - reg[REG_DOB_OFF]) * dh


@kernel
def _blk_fc(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Coulomb friction compensation ``u += T_c_hat sat(v_hat / v_c)`` (docs/dob.md); par = [T_c_hat, v_c]."""
    r = reg[REG_VEL] / par[p0 + 1]
    r = min(max(r, -1.0), 1.0)
    u = par[p0] * r
    sig[g0] = u
    reg[REG_U] += u


@kernel
def _blk_lpf(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """The paper's sensor filter as a discrete state-variable filter on both angles (Section 4).

    Per axis ``[angle_f, rate_f] = C z + D u``, ``z+ = A z + B u`` (Tustin of ``x1' = x2``,
    ``x2' = wn^2 (u - x1) - 2 zeta wn x2``); started at the DC steady state of the first measurement.
    par = [A (4), B (2), C (4), D (2), (I - A)^-1 B (2), replace_angles]; state = [z_theta, z_phi, started].
    Writes the rate estimates into the working measurement [.., .., theta_dot_f, phi_dot_f] (and the arm rate
    into REG_VEL), and with replace_angles also the filtered angles. Signals: filtered angles and rates.
    """
    o_a = p0
    o_b = p0 + 4
    o_c = p0 + 6
    o_d = p0 + 10
    o_ss = p0 + 12
    if st[s0 + 4] < 0.5:
        for ax in range(2):
            st[s0 + 2 * ax] = par[o_ss] * y[ax]
            st[s0 + 2 * ax + 1] = par[o_ss + 1] * y[ax]
        st[s0 + 4] = 1.0
    for ax in range(2):
        u = y[ax]
        z0 = st[s0 + 2 * ax]
        z1 = st[s0 + 2 * ax + 1]
        yf = par[o_c] * z0 + par[o_c + 1] * z1 + par[o_d] * u
        vf = par[o_c + 2] * z0 + par[o_c + 3] * z1 + par[o_d + 1] * u
        st[s0 + 2 * ax] = par[o_a] * z0 + par[o_a + 1] * z1 + par[o_b] * u
        st[s0 + 2 * ax + 1] = par[o_a + 2] * z0 + par[o_a + 3] * z1 + par[o_b + 1] * u
        if par[p0 + 14] > 0.5:
            y[ax] = yf
        y[2 + ax] = vf
        sig[g0 + ax] = yf
        sig[g0 + 2 + ax] = vf
    reg[REG_VEL] = y[2]


@kernel
def _blk_swing(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Energy swing-up (Astrom & Furuta 2000) and the catch / fall-back supervisor (docs/swingup.md).

    Reads [theta, phi (unwrapped), theta', phi'] from the working measurement. Computes the arm acceleration
    a_ref = sat(k_E (E - E_ref) sgn(phi' cos phi)) - k_th theta - k_thd theta', realised by collocated partial
    feedback linearisation of Eq. (1), saturated. Catches when |wrap(phi)| < catch_angle and
    |E| / (2 m g l) < catch_energy, falls back when |wrap(phi)| > fall_angle. In balance mode it rewrites the
    working phi to its wrapped value for the balance law behind it and shifts theta by an offset that holds
    the arm error within +-theta_clip at the catch and then returns to zero at theta_rate (so the balance law
    sees a continuous, consistent arm angle); it requests a re-seed at the catch and fades the DOB in.
    Signals: mode, energy, u_swing.
    par = [m, g, l, R, J_arm, J_pen, c, b_p, k_E, a_max, E_ref, k_th, k_thd, eps, catch_angle, catch_energy,
           fall_angle, theta_clip, fade_time, dt, torque_limit, theta_rate];
    state = [mode, phi_offset, fade_t, theta_offset].
    """
    m, g, l, R = par[p0], par[p0 + 1], par[p0 + 2], par[p0 + 3]
    J_arm, J_pen, c, bp = par[p0 + 4], par[p0 + 5], par[p0 + 6], par[p0 + 7]
    kE, amax, Eref, kth, kthd, eps = par[p0 + 8], par[p0 + 9], par[p0 + 10], par[p0 + 11], par[p0 + 12], par[p0 + 13]
    c_ang, c_en, f_ang, th_clip, fade, dt, lim = (
        par[p0 + 14],
        par[p0 + 15],
        par[p0 + 16],
        par[p0 + 17],
        par[p0 + 18],
        par[p0 + 19],
        par[p0 + 20],
    )
    th_rate = par[p0 + 21]
    th, ph, thd, phd = y[0], y[1], y[2], y[3]
    G = J_pen + m * l * l
    sp, cp = np.sin(ph), np.cos(ph)
    E = 0.5 * G * phd * phd + m * g * l * (cp - 1.0)
    a = kE * (E - Eref) * np.tanh(phd * cp / eps)
    a = min(max(a, -amax), amax) - kth * th - kthd * thd
    ml2, mlR = m * l * l, m * l * R
    phdd = (m * g * l * sp + ml2 * sp * cp * thd * thd - mlR * cp * a - bp * phd) / G
    tau = (J_arm + m * (R * R + l * l * sp * sp)) * a + mlR * cp * phdd
    tau += (c + ml2 * 2.0 * sp * cp * phd) * thd - mlR * sp * phd * phd
    tau = min(max(tau, -lim), lim)
    wrapped = ph - 2.0 * np.pi * np.floor((ph + np.pi) / (2.0 * np.pi))
    reg[REG_RESEED] = 0.0
    mode = st[s0]
    if mode < 0.5:
        if abs(wrapped) < c_ang and abs(E) / (2.0 * m * g * l) < c_en:
            mode = 1.0
            st[s0 + 1] = ph - wrapped
            st[s0 + 2] = 0.0
            st[s0 + 3] = th - min(max(th, -th_clip), th_clip)
            reg[REG_RESEED] = 1.0
    elif abs(wrapped) > f_ang:
        mode = 0.0
    st[s0] = mode
    reg[REG_MODE] = mode
    reg[REG_USW] = tau
    if mode > 0.5:
        st[s0 + 2] += dt
        reg[REG_DOB_OFF] = max(0.0, 1.0 - st[s0 + 2] / fade) if fade > 0.0 else 0.0
        y[1] = ph - st[s0 + 1]
        off = st[s0 + 3]
        step = th_rate * dt
        off = off - step if off > step else (off + step if off < -step else 0.0)
        st[s0 + 3] = off
        y[0] = th - off
    else:
        reg[REG_DOB_OFF] = 1.0
    sig[g0] = mode
    sig[g0 + 1] = E
    sig[g0 + 2] = tau


@kernel
def _blk_table(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Play back a torque table, one entry per sample (an excitation); par = [n, u_0 .. u_n-1]; state = [k]."""
    n = int(par[p0])
    k = int(st[s0])
    u = par[p0 + 1 + min(k, n - 1)]
    st[s0] = k + 1
    sig[g0] = u
    reg[REG_U] += u


@kernel
def _blk_vel_pi(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """PI loop on the arm-rate estimate y[2] through a staircase of set points (friction identification).

    par = [k_p, T_i, dt, hold, n_levels, levels...]; state = [integral, k]. Signals: v_ref, v_hat.
    """
    kp, ti, dt, hold = par[p0], par[p0 + 1], par[p0 + 2], par[p0 + 3]
    nl = int(par[p0 + 4])
    k = st[s0 + 1]
    j = min(int(k * dt / hold + 1e-9), nl - 1)
    v_ref = par[p0 + 5 + j]
    e = v_ref - y[2]
    st[s0] += e * dt
    st[s0 + 1] = k + 1.0
    u = kp * (e + st[s0] / ti)
    sig[g0] = v_ref
    sig[g0 + 1] = y[2]
    reg[REG_U] += u


@kernel
def _blk_select(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """In swing-up mode the swing-up torque replaces the balance law's output (placed before the limit)."""
    if reg[REG_MODE] < 0.5:
        reg[REG_U] = reg[REG_USW]


@inline_kernel
def controller_step(t, y, codes, par, poff, st, soff, sig, goff, reg):  # pragma: no cover - compiled
    """Run every block of one controller for one sample; returns the torque command [N m].

    The blocks read (and a front-end filter rewrites) the working measurement ``reg[REG_Y0:]``, a copy of
    ``y`` padded with zeros to four entries; ``reg`` holds ``n_registers(y.size)`` slots.
    """
    reg[REG_U] = 0.0
    reg[REG_T] = t
    yw = reg[REG_Y0:]
    for i in range(yw.size):
        yw[i] = y[i] if i < y.size else 0.0
    y = yw
    for b in range(codes.size):
        c = codes[b]
        if c == BLK_STATE_FB:
            _blk_state_fb(par, poff[b], st, soff[b], sig, goff[b], y, reg)
        elif c == BLK_SAT:
            _blk_sat(par, poff[b], st, soff[b], sig, goff[b], y, reg)
        elif c == BLK_OFSMC:
            _blk_ofsmc(par, poff[b], st, soff[b], sig, goff[b], y, reg)
        elif c == BLK_DOB:
            _blk_dob(par, poff[b], st, soff[b], sig, goff[b], y, reg)
        elif c == BLK_FC:
            _blk_fc(par, poff[b], st, soff[b], sig, goff[b], y, reg)
        elif c == BLK_LPF:
            _blk_lpf(par, poff[b], st, soff[b], sig, goff[b], y, reg)
        elif c == BLK_SWING:
            _blk_swing(par, poff[b], st, soff[b], sig, goff[b], y, reg)
        elif c == BLK_SELECT:
            _blk_select(par, poff[b], st, soff[b], sig, goff[b], y, reg)
        elif c == BLK_TABLE:
            _blk_table(par, poff[b], st, soff[b], sig, goff[b], y, reg)
        elif c == BLK_VEL_PI:
            _blk_vel_pi(par, poff[b], st, soff[b], sig, goff[b], y, reg)
    return reg[REG_U]
