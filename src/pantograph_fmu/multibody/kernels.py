"""Compiled kernels of the planar multibody model: constraints, forces and one generalized-α step.

Every quantity is computed here once, with loops over joints and elements (numba):
the vectorised numpy versions cost about 1 ms per evaluation for the pantograph's
18 coordinates, dominated by call overhead, and a step needs several. The
wrappers in ``model`` and ``integrator`` document the mathematics; these are the
same formulas in compiled form. Body index ``nb`` (one past the last body) is
the ground, whose pose ``ground`` (x, z, θ) and velocity ``ground_v`` are given
(the moving base: the vehicle's roof).
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _pose(q, nb, body, ground):
    if body == nb:
        return ground[0], ground[1], ground[2]
    return q[3 * body], q[3 * body + 1], q[3 * body + 2]


@njit(cache=True, inline="always")
def _arm(theta, sx, sz):
    c, s = np.cos(theta), np.sin(theta)
    return c * sx - s * sz, s * sx + c * sz


@njit(cache=True, boundscheck=False)
def constraint_terms(q, ground, lam, targets, rev_a, rev_b, rev_sa, rev_sb, pri_a, pri_b, pri_sa, pri_sb, pri_normal,
                     pri_angle, drv_body, drv_s, drv_dir):
    """(Φ, Φ_q, the angle–angle diagonal of d(Φ_qᵀλ)/dq) at q (prismatic second derivatives left out).

    Φ_q and the diagonal have three more columns, the ground's (Φ's dependence on the base).
    """
    n = q.shape[0]
    nb = n // 3
    nr, npri, nd = rev_a.shape[0], pri_a.shape[0], drv_body.shape[0]
    m = 2 * nr + 2 * npri + nd
    phi = np.zeros(m)
    jac = np.zeros((m, n + 3))
    hdiag = np.zeros(n + 3)
    for k in range(nr):
        a, b = rev_a[k], rev_b[k]
        xa, za, ta = _pose(q, nb, a, ground)
        xb, zb, tb = _pose(q, nb, b, ground)
        ax, az = _arm(ta, rev_sa[k, 0], rev_sa[k, 1])
        bx, bz = _arm(tb, rev_sb[k, 0], rev_sb[k, 1])
        phi[2 * k] = xa + ax - xb - bx
        phi[2 * k + 1] = za + az - zb - bz
        lx, lz = lam[2 * k], lam[2 * k + 1]
        jac[2 * k, 3 * a] = 1.0
        jac[2 * k + 1, 3 * a + 1] = 1.0
        jac[2 * k, 3 * a + 2] = -az
        jac[2 * k + 1, 3 * a + 2] = ax
        hdiag[3 * a + 2] -= lx * ax + lz * az
        jac[2 * k, 3 * b] = -1.0
        jac[2 * k + 1, 3 * b + 1] = -1.0
        jac[2 * k, 3 * b + 2] = bz
        jac[2 * k + 1, 3 * b + 2] = -bx
        hdiag[3 * b + 2] += lx * bx + lz * bz
    for k in range(npri):
        r = 2 * nr + 2 * k
        a, b = pri_a[k], pri_b[k]
        xa, za, ta = _pose(q, nb, a, ground)
        xb, zb, tb = _pose(q, nb, b, ground)
        ax, az = _arm(ta, pri_sa[k, 0], pri_sa[k, 1])
        bx, bz = _arm(tb, pri_sb[k, 0], pri_sb[k, 1])
        nx, nz = _arm(ta, pri_normal[k, 0], pri_normal[k, 1])
        dx, dz = xb + bx - xa - ax, zb + bz - za - az
        phi[r] = tb - ta - pri_angle[k]
        phi[r + 1] = nx * dx + nz * dz
        jac[r, 3 * b + 2] = 1.0
        jac[r + 1, 3 * b] = nx
        jac[r + 1, 3 * b + 1] = nz
        jac[r + 1, 3 * b + 2] = -nx * bz + nz * bx
        jac[r, 3 * a + 2] = -1.0
        jac[r + 1, 3 * a] = -nx
        jac[r + 1, 3 * a + 1] = -nz
        # the arm moves with body a, and so does the normal
        jac[r + 1, 3 * a + 2] = nx * az - nz * ax - nz * dx + nx * dz
    for k in range(nd):
        r = 2 * nr + 2 * npri + k
        b = drv_body[k]
        xb, zb, tb = _pose(q, nb, b, ground)
        bx, bz = _arm(tb, drv_s[k, 0], drv_s[k, 1])
        ex, ez = drv_dir[k, 0], drv_dir[k, 1]
        phi[r] = ex * (xb + bx) + ez * (zb + bz) - targets[k]
        jac[r, 3 * b] = ex
        jac[r, 3 * b + 1] = ez
        jac[r, 3 * b + 2] = -ex * bz + ez * bx
        hdiag[3 * b + 2] -= lam[r] * (ex * bx + ez * bz)
    return phi, jac, hdiag


@njit(cache=True, inline="always")
def _spring(q, v, nb, ground, ground_v, k, spring_a, spring_b, spring_sa, spring_sb, spring_k, spring_c,
            spring_free):
    """Spring-damper ``k``: its tension k (length − free length) + c d(length)/dt, its length, its
    direction (ex, ez) from a to b, and its attachment arms (ax, az), (bx, bz) on bodies a and b."""
    a, b = spring_a[k], spring_b[k]
    xa, za, ta = _pose(q, nb, a, ground)
    xb, zb, tb = _pose(q, nb, b, ground)
    ax, az = _arm(ta, spring_sa[k, 0], spring_sa[k, 1])
    bx, bz = _arm(tb, spring_sb[k, 0], spring_sb[k, 1])
    dx, dz = xb + bx - xa - ax, zb + bz - za - az
    length = np.sqrt(dx * dx + dz * dz)
    ex, ez = dx / length, dz / length
    vax, vaz, wa = _pose(v, nb, a, ground_v)
    vbx, vbz, wb = _pose(v, nb, b, ground_v)
    rate = ex * (vbx - wb * bz - vax + wa * az) + ez * (vbz + wb * bx - vaz - wa * ax)
    return spring_k[k] * (length - spring_free[k]) + spring_c[k] * rate, length, ex, ez, ax, az, bx, bz


@njit(cache=True, boundscheck=False)
def force_terms(q, v, ground, ground_v, inputs, gravity, spring_a, spring_b, spring_sa, spring_sb, spring_k, spring_c, spring_free,
                torsion_a, torsion_b, torsion_k, torsion_c, torsion_free, force_body, force_s, force_dir, torque_a,
                torque_b, tangents=True):
    """(f, K_t, C_t): applied generalized force and its tangents −∂f/∂q, −∂f/∂q̇ (springs only:
    the dampers' geometric terms and the point forces' load stiffness are left out).

    ``tangents`` False: K_t and C_t are empty (0 × 0; a Newton residual needs f only, the same f).
    """
    n = q.shape[0]
    nb = n // 3
    f = gravity.copy()
    size = n if tangents else 0
    kt = np.zeros((size, size))
    ct = np.zeros((size, size))
    g = np.zeros((2, 6))
    cols = np.zeros(6, np.int64)
    along = np.empty(6)
    for k in range(spring_a.shape[0]):
        a, b = spring_a[k], spring_b[k]
        tension, length, ex, ez, ax, az, bx, bz = _spring(q, v, nb, ground, ground_v, k, spring_a, spring_b,
                                                          spring_sa, spring_sb, spring_k, spring_c, spring_free)
        # G = d(pb - pa)/d(q_a, q_b), 2 x 6
        g[:, :] = 0.0
        g[0, 0], g[1, 1], g[0, 2], g[1, 2] = -1.0, -1.0, az, -ax
        g[0, 3], g[1, 4], g[0, 5], g[1, 5] = 1.0, 1.0, -bz, bx
        for i in range(3):
            cols[i] = 3 * a + i if a < nb else -1
            cols[3 + i] = 3 * b + i if b < nb else -1
        for i in range(6):
            along[i] = ex * g[0, i] + ez * g[1, i]
        for i in range(6):
            if cols[i] < 0:
                continue
            f[cols[i]] -= tension * along[i]
            if not tangents:
                continue
            for j in range(6):
                if cols[j] < 0:
                    continue
                across = ((g[0, i] - ex * along[i]) * (g[0, j] - ex * along[j])
                          + (g[1, i] - ez * along[i]) * (g[1, j] - ez * along[j]))
                kt[cols[i], cols[j]] += spring_k[k] * along[i] * along[j] + tension / length * across
                ct[cols[i], cols[j]] += spring_c[k] * along[i] * along[j]
    for k in range(torsion_a.shape[0]):
        a, b = torsion_a[k], torsion_b[k]
        _, _, ta = _pose(q, nb, a, ground)
        _, _, tb = _pose(q, nb, b, ground)
        _, _, wa = _pose(v, nb, a, ground_v)
        _, _, wb = _pose(v, nb, b, ground_v)
        torque = -torsion_k[k] * (tb - ta - torsion_free[k]) - torsion_c[k] * (wb - wa)
        for i, sign in ((3 * b + 2, 1.0), (3 * a + 2, -1.0)):
            if i >= n:
                continue
            f[i] += sign * torque
            for j, other in ((3 * b + 2, 1.0), (3 * a + 2, -1.0)):
                if j < n and tangents:
                    kt[i, j] += sign * other * torsion_k[k]
                    ct[i, j] += sign * other * torsion_c[k]
    nf = force_body.shape[0]
    for k in range(nf):
        b = force_body[k]
        _, _, tb = _pose(q, nb, b, ground)
        bx, bz = _arm(tb, force_s[k, 0], force_s[k, 1])
        ex, ez = force_dir[k, 0], force_dir[k, 1]
        f[3 * b] += inputs[k] * ex
        f[3 * b + 1] += inputs[k] * ez
        f[3 * b + 2] += inputs[k] * (-ex * bz + ez * bx)
    for k in range(torque_b.shape[0]):
        if torque_b[k] < nb:
            f[3 * torque_b[k] + 2] += inputs[nf + k]
        if torque_a[k] < nb:
            f[3 * torque_a[k] + 2] -= inputs[nf + k]
    return f, kt, ct


@njit(cache=True, boundscheck=False)
def lu_factor(a):
    """In-place LU decomposition with partial pivoting; returns the row permutation."""
    n = a.shape[0]
    perm = np.arange(n)
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(a[i, k]) > abs(a[p, k]):
                p = i
        if a[p, k] == 0.0:
            raise ZeroDivisionError("singular iteration matrix")
        if p != k:
            for j in range(n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
            perm[k], perm[p] = perm[p], perm[k]
        pivot = a[k, k]
        for i in range(k + 1, n):
            a[i, k] /= pivot
            factor = a[i, k]
            if factor != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= factor * a[k, j]
    return perm


@njit(cache=True, boundscheck=False)
def lu_solve(lu, perm, b):
    n = b.shape[0]
    x = np.empty(n)
    for i in range(n):
        x[i] = b[perm[i]]
    for i in range(n):
        for j in range(i):
            x[i] -= lu[i, j] * x[j]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            x[i] -= lu[i, j] * x[j]
        x[i] /= lu[i, i]
    return x


@njit(cache=True, boundscheck=False)
def generalized_alpha_step(q0, v0, acc0, alg0, lam0, tau0, h, alpha_m, alpha_f, beta, gamma, inputs, targets,
                           ground, ground_v, mass, gravity, rev_a, rev_b, rev_sa, rev_sb, pri_a, pri_b, pri_sa, pri_sb,
                           pri_normal, pri_angle, drv_body, drv_s, drv_dir, spring_a, spring_b, spring_sa, spring_sb,
                           spring_k, spring_c, spring_free, torsion_a, torsion_b, torsion_k, torsion_c, torsion_free,
                           force_body, force_s, force_dir, torque_a, torque_b, friction_joints, friction_Nm, friction_m,
                           creep, tolerance, max_iterations):
    """One index-3 generalized-α step with joint friction (see ``integrator`` for the equations).

    ``lam0`` are the reactions [N], ``tau0`` the friction torques of ``friction_joints``
    [N·m]; ``ground``, ``ground_v`` the base's pose and velocity at the end of the step. Returns (q, v, q̈, a, λ, τ,
    iterations); iterations < 0 if it failed. (:func:`generalized_alpha_step_into` with new arrays.)
    """
    n, m, nr = q0.shape[0], lam0.shape[0], friction_joints.shape[0]
    q1, v1, acc1, a1, lam, tau = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(m), np.empty(nr)
    size = n + m + nr
    iterations = generalized_alpha_step_into(
        q0, v0, acc0, alg0, lam0, tau0, h, alpha_m, alpha_f, beta, gamma, inputs, targets, ground, ground_v, mass,
        gravity, rev_a, rev_b, rev_sa, rev_sb, pri_a, pri_b, pri_sa, pri_sb, pri_normal, pri_angle, drv_body, drv_s,
        drv_dir, spring_a, spring_b, spring_sa, spring_sb, spring_k, spring_c, spring_free, torsion_a, torsion_b,
        torsion_k, torsion_c, torsion_free, force_body, force_s, force_dir, torque_a, torque_b, friction_joints,
        friction_Nm, friction_m, creep, tolerance, max_iterations, q1, v1, acc1, a1, lam, tau,
        np.empty((size, size)), np.empty(size, np.int64), np.empty(nr, np.bool_), False)
    return q1, v1, acc1, a1, lam, tau, iterations


@njit(cache=True, boundscheck=False)
def generalized_alpha_step_into(q0, v0, acc0, alg0, lam0, tau0, h, alpha_m, alpha_f, beta, gamma, inputs, targets,
                                ground, ground_v, mass, gravity, rev_a, rev_b, rev_sa, rev_sb, pri_a, pri_b, pri_sa,
                                pri_sb, pri_normal, pri_angle, drv_body, drv_s, drv_dir, spring_a, spring_b, spring_sa,
                                spring_sb, spring_k, spring_c, spring_free, torsion_a, torsion_b, torsion_k, torsion_c,
                                torsion_free, force_body, force_s, force_dir, torque_a, torque_b, friction_joints,
                                friction_Nm, friction_m, creep, tolerance, max_iterations, q1, v1, acc1, a1, lam_out,
                                tau_out, first_lu, first_perm, first_sticking, reuse_first):
    """:func:`generalized_alpha_step` writing (q, v, q̈, a, λ, τ) into ``q1`` … ``tau_out``; returns the iterations.

    The first iteration matrix is built from the start of the step alone (state, step, scheme and the
    base's motion; not the inputs), into ``first_lu``, ``first_perm`` (its LU) and ``first_sticking``
    (the joints it has sticking). ``reuse_first`` true: they hold the factorisation of a step from the
    same start with the same step and base motion (a fixed-point iteration's repeated step), which is
    used instead of building it again -- the same numbers, so the same result bit for bit.
    """
    n = q0.shape[0]
    nb = n // 3
    nr = friction_joints.shape[0]
    m = 2 * rev_a.shape[0] + 2 * pri_a.shape[0] + drv_body.shape[0]
    size = n + m + nr
    beta_p = (1 - alpha_m) / ((1 - alpha_f) * beta * h * h)
    gamma_p = gamma / (beta * h)
    creep_s = creep * beta_p / gamma_p
    q_pred = q0 + h * v0 + (h * h * (0.5 - beta)) * alg0
    v_pred = v0 + (h * (1 - gamma)) * alg0
    acc_known = (alpha_m * alg0 - alpha_f * acc0) / (1 - alpha_f)
    # rows of W: relative angular velocity of each friction joint
    w_b = np.full(nr, -1, np.int64)
    w_a = np.full(nr, -1, np.int64)
    for k in range(nr):
        j = friction_joints[k]
        if rev_b[j] < nb:
            w_b[k] = 3 * rev_b[j] + 2
        if rev_a[j] < nb:
            w_a[k] = 3 * rev_a[j] + 2
    # friction limits from the reactions at the start of the step (scaled like the torques): held
    # fixed during the iteration, which otherwise can cycle between sticking and slipping
    limit = np.empty(nr)
    for k in range(nr):
        j = friction_joints[k]
        limit[k] = (friction_Nm[k] + friction_m[k] * np.sqrt(lam0[2 * j] ** 2 + lam0[2 * j + 1] ** 2)) / beta_p
    for i in range(n):
        q1[i] = q0[i] + h * v0[i] + (0.5 * h * h) * alg0[i]
    lam = lam0 / beta_p
    tau = tau0 / beta_p
    r = np.empty(size)
    sticking = np.zeros(nr, np.bool_)
    factored = np.zeros(nr, np.bool_)
    lu, perm = first_lu, first_perm      # the matrix in use: the first one until a rebuild
    rebuilt = np.empty((0, 0))
    have_factor = False
    previous = np.inf
    change = np.inf
    iterations = -1
    trial = np.empty(nr)
    for iteration in range(max_iterations + 1):
        # the iterate's rates (in place: the formulas after the loop, element by element)
        for i in range(n):
            a1[i] = (q1[i] - q_pred[i]) / (beta * h * h)
            v1[i] = v_pred[i] + (gamma * h) * a1[i]
            acc1[i] = (1 - alpha_m) / (1 - alpha_f) * a1[i] + acc_known[i]
        # the joints' friction law at the iterate; relative angular velocity: a joint on the ground turns
        # against the base's rate
        for k in range(nr):
            omega = 0.0
            omega += v1[w_b[k]] if w_b[k] >= 0 else ground_v[2]
            omega -= v1[w_a[k]] if w_a[k] >= 0 else ground_v[2]
            trial[k] = tau[k] - omega / gamma_p - creep_s * tau[k]
            sticking[k] = abs(trial[k]) <= limit[k]
        # converged: the last update small and no joint changed between sticking and slipping (the
        # residual at this iterate is not needed)
        if iteration > 0 and change <= tolerance and np.array_equal(sticking, factored):
            iterations = iteration
            break
        if iteration == max_iterations:
            break
        phi, jac, hdiag = constraint_terms(q1, ground, lam, targets, rev_a, rev_b, rev_sa, rev_sb, pri_a, pri_b, pri_sa,
                                           pri_sb, pri_normal, pri_angle, drv_body, drv_s, drv_dir)
        f, _, _ = force_terms(q1, v1, ground, ground_v, inputs, gravity, spring_a, spring_b, spring_sa, spring_sb,
                              spring_k, spring_c, spring_free, torsion_a, torsion_b, torsion_k, torsion_c, torsion_free,
                              force_body, force_s, force_dir, torque_a, torque_b, False)
        for i in range(n):
            r[i] = mass[i] * acc1[i] / beta_p - f[i] / beta_p
        for c in range(m):
            r[n + c] = phi[c]
            for i in range(n):
                r[i] += jac[c, i] * lam[c]
        for k in range(nr):
            if w_b[k] >= 0:
                r[w_b[k]] -= tau[k]
            if w_a[k] >= 0:
                r[w_a[k]] += tau[k]
            r[n + m + k] = tau[k] - min(max(trial[k], -limit[k]), limit[k])
        if iteration == 0 and reuse_first and np.array_equal(sticking, first_sticking):
            factored[:] = sticking
            have_factor = True
        elif not have_factor or not np.array_equal(sticking, factored):
            if iteration > 0 and rebuilt.shape[0] == 0:
                rebuilt = np.empty((size, size))   # keep the first factorisation for a repeated step
            if iteration > 0:
                lu = rebuilt
            # the tangents only here: the residuals need the force alone
            _, kt, ct = force_terms(q1, v1, ground, ground_v, inputs, gravity, spring_a, spring_b, spring_sa,
                                    spring_sb, spring_k, spring_c, spring_free, torsion_a, torsion_b, torsion_k,
                                    torsion_c, torsion_free, force_body, force_s, force_dir, torque_a, torque_b)
            lu[:, :] = 0.0
            for i in range(n):
                lu[i, i] = mass[i] + hdiag[i]
                for j in range(n):
                    lu[i, j] += (kt[i, j] + gamma_p * ct[i, j]) / beta_p
            for c in range(m):
                for i in range(n):
                    lu[i, n + c] = jac[c, i]
                    lu[n + c, i] = jac[c, i]
            for k in range(nr):
                row, col = n + m + k, n + m + k
                if w_b[k] >= 0:
                    lu[w_b[k], col] = -1.0
                if w_a[k] >= 0:
                    lu[w_a[k], col] = 1.0
                if sticking[k]:
                    if w_b[k] >= 0:
                        lu[row, w_b[k]] = 1.0
                    if w_a[k] >= 0:
                        lu[row, w_a[k]] = -1.0
                    lu[row, col] = creep_s
                else:
                    lu[row, col] = 1.0
            if iteration > 0:
                perm = lu_factor(lu)
            else:
                first_perm[:] = lu_factor(lu)
                first_sticking[:] = sticking
            factored[:] = sticking
            have_factor = True
        dx = lu_solve(lu, perm, r)
        change = 0.0
        for i in range(n):
            q1[i] -= dx[i]
            change = max(change, abs(dx[i]))
        for c in range(m):
            lam[c] -= dx[n + c]
        for k in range(nr):
            tau[k] -= dx[n + m + k]
        if change > 0.25 * previous:       # slow: rebuild the matrix at the next iterate
            have_factor = False
        previous = change
    for i in range(n):
        a1[i] = (q1[i] - q_pred[i]) / (beta * h * h)
        v1[i] = v_pred[i] + (gamma * h) * a1[i]
        acc1[i] = (1 - alpha_m) / (1 - alpha_f) * a1[i] + acc_known[i]
    for c in range(m):
        lam_out[c] = lam[c] * beta_p
    for k in range(nr):
        tau_out[k] = tau[k] * beta_p
    return iterations


@njit(cache=True, boundscheck=False)
def ground_load(q, acc, mass, gravity, inputs, from_outside, force_body, force_s, force_dir, torque_a, torque_b,
                origin):
    """The system's load (Fx, Fz, moment about ``origin``) on the ground: the outside forces (gravity,
    the inputs flagged ``from_outside``: their reactions are not on the ground) less the inertia forces,
    Σ F − Σ m q̈; the ground takes the rest (joint reactions, the inputs acting from it)."""
    nb = q.shape[0] // 3
    fx, fz, moment = 0.0, 0.0, 0.0
    for b in range(nb):
        x, z = q[3 * b] - origin[0], q[3 * b + 1] - origin[1]
        gx = gravity[3 * b] - mass[3 * b] * acc[3 * b]
        gz = gravity[3 * b + 1] - mass[3 * b + 1] * acc[3 * b + 1]
        fx += gx
        fz += gz
        moment += gravity[3 * b + 2] - mass[3 * b + 2] * acc[3 * b + 2] + x * gz - z * gx
    nf = force_body.shape[0]
    for k in range(nf):
        if not from_outside[k]:
            continue
        b = force_body[k]
        bx, bz = _arm(q[3 * b + 2], force_s[k, 0], force_s[k, 1])
        ex, ez = inputs[k] * force_dir[k, 0], inputs[k] * force_dir[k, 1]
        fx += ex
        fz += ez
        moment += (q[3 * b] + bx - origin[0]) * ez - (q[3 * b + 1] + bz - origin[1]) * ex
    for k in range(torque_b.shape[0]):
        if from_outside[nf + k]:      # a torque between two bodies has no net moment
            moment += inputs[nf + k] * ((torque_b[k] < nb) - (torque_a[k] < nb))
    return fx, fz, moment


@njit(cache=True, boundscheck=False)
def spring_tensions(q, v, ground, ground_v, springs, spring_a, spring_b, spring_sa, spring_sb, spring_k, spring_c,
                    spring_free):
    """The tension k (length − free length) + c d(length)/dt of each spring-damper in ``springs``
    (``_spring``, as ``force_terms`` computes it)."""
    nb = q.shape[0] // 3
    out = np.empty(springs.shape[0])
    for i in range(springs.shape[0]):
        out[i] = _spring(q, v, nb, ground, ground_v, springs[i], spring_a, spring_b, spring_sa, spring_sb, spring_k,
                         spring_c, spring_free)[0]
    return out
