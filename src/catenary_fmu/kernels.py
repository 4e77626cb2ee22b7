"""Compiled parts of the catenary's time step: :func:`step` is one whole step in one call.

- ``predict_rhs`` and ``correct``: the operations of
  :class:`modelkit.integrators.GeneralizedAlpha` fused into few passes over
  the 9000-odd unknowns (``tests/test_integrators.py`` checks both give the same numbers);
- ``resolve_contact``, ``add_response`` and ``element_setup``: the active-set resolution of slack
  droppers and contact on the reduced system (described in :mod:`catenary_fmu.dynamics`), the
  responses added over the windows where they are not zero;
- ``enter_element``: the switch to a new contact element in one call (its nodes' slots, the
  local solves of a new node's columns, ``element_setup``) on the same packed buffers;
- ``step``: prediction, right-hand side, the block-tridiagonal solve
  (:mod:`catenary_fmu.blocksolve`), the active set, its response, the correction
  and the outputs at the contact point, into buffers the caller owns, packed in two
  (:class:`Floats`, :class:`Integers`; nothing is allocated in the step but the reduced
  system when droppers are slack and the few rows a chain product puts aside).

In numpy these cost several times the banded solve itself, in temporaries and
interpreter overhead; ``make bench`` measures the step against that solve.
Matrices come in chain storage (:mod:`catenary_fmu.chains`): six numbers a row and a few point entries.
"""
from __future__ import annotations

from enum import IntEnum, auto

import numpy as np
from numba import njit

from .blocksolve import BLOCK, backward_into, forward_into, solve_local_into
from .chains import PAD, accumulate, clear_ends, spread_pair
from .geometry import CONTACT_V, CONTACT_W, CONTACT_WSLOPE, DOFS_PER_NODE
from .packing import blocks, cube, matrix, vector


@njit(cache=True, boundscheck=False)
def predict_rhs(d, v, a, load_new, load_old, coefficients, mass, stiffness, work,
                rhs):  # pragma: no cover - compiled
    """The right-hand side r of K_eff d₁ = r (see GeneralizedAlpha.rhs), the predictors d̃, ṽ
    computed on the way (:func:`correct` computes them again, the same numbers, rather than
    keep them):

        r = c_k F₁ + α_f F₀ + M u_M + K u_K,  u_M = c_m d̃ − α_m a + a_R e,  u_K = −α_f d + b_R e,

    e = c_c d̃ − c_k ṽ − α_f v the operand of the Rayleigh damping C = a_R M + b_R K, folded into
    the products of M and K (the K product only when α_f or b_R is not zero). ``coefficients`` =
    (h, β, γ, α_m, α_f, c_m, c_c, c_k, a_R, b_R); ``mass`` and ``stiffness`` as
    :func:`catenary_fmu.chains.by_chains` stores them; ``work`` (4, n + 16): the two operands.
    """
    h, beta, gamma = coefficients[0], coefficients[1], coefficients[2]
    alpha_m, alpha_f, c_m, c_c, c_k = coefficients[3], coefficients[4], coefficients[5], coefficients[6], coefficients[7]
    a_r, b_r = coefficients[8], coefficients[9]
    damped = a_r != 0.0 or b_r != 0.0
    with_stiffness = alpha_f != 0.0 or b_r != 0.0
    work_m, work_k = work[0:2], work[2:4]
    clear_ends(work_m)
    clear_ends(work_k)
    # Each pair's operands straight into the spread form (spread_pair), into streams sliced from
    # the first unknown so that the loops' indices count from zero: numba then tests no index
    # for a negative value, and the loops vectorise; the loads' part of r on the same pass. The
    # test for u_K is outside them.
    n = d.size
    m_low, m_high = work_m[0, PAD:PAD + n], work_m[1, PAD:PAD + n]
    k_low, k_high = work_k[0, PAD:PAD + n], work_k[1, PAD:PAD + n]
    if with_stiffness:
        for p in range(n // 2):
            q = 2 * p
            um0, uk0 = _operands(d[q], v[q], a[q], h, beta, gamma, alpha_m, alpha_f, c_m, c_c, c_k, a_r, b_r, damped)
            um1, uk1 = _operands(d[q + 1], v[q + 1], a[q + 1], h, beta, gamma, alpha_m, alpha_f, c_m, c_c, c_k,
                                 a_r, b_r, damped)
            m_low[q] = m_low[q + 1] = um0
            m_high[q] = m_high[q + 1] = um1
            k_low[q] = k_low[q + 1] = uk0
            k_high[q] = k_high[q + 1] = uk1
            rhs[q] = c_k * load_new[q] + alpha_f * load_old[q]
            rhs[q + 1] = c_k * load_new[q + 1] + alpha_f * load_old[q + 1]
    else:
        for p in range(n // 2):
            q = 2 * p
            um0 = _operands(d[q], v[q], a[q], h, beta, gamma, alpha_m, alpha_f, c_m, c_c, c_k, a_r, b_r, damped)[0]
            um1 = _operands(d[q + 1], v[q + 1], a[q + 1], h, beta, gamma, alpha_m, alpha_f, c_m, c_c, c_k, a_r, b_r,
                            damped)[0]
            m_low[q] = m_low[q + 1] = um0
            m_high[q] = m_high[q + 1] = um1
            rhs[q] = c_k * load_new[q] + alpha_f * load_old[q]
            rhs[q + 1] = c_k * load_new[q + 1] + alpha_f * load_old[q + 1]
    accumulate(rhs, mass, work_m)
    if with_stiffness:
        accumulate(rhs, stiffness, work_k)


@njit(cache=True, inline="always")
def _operands(d, v, a, h, beta, gamma, alpha_m, alpha_f, c_m, c_c, c_k, a_r, b_r,
              damped):  # pragma: no cover - compiled
    """u_M and u_K of :func:`predict_rhs` of one unknown (d, v, a its values: scalars, so that
    the inlined call takes no reference counts in the loop)."""
    d_pred = d + h * v + h * h * (0.5 - beta) * a
    u_m = c_m * d_pred - alpha_m * a
    u_k = -alpha_f * d
    if damped:
        v_pred = v + h * (1.0 - gamma) * a
        e = c_c * d_pred - c_k * v_pred - alpha_f * v
        u_m = u_m + a_r * e
        u_k = u_k + b_r * e
    return u_m, u_k


@njit(cache=True, boundscheck=False)
def correct(d1, d, v, a, beta, gamma, h, v1, a1):  # pragma: no cover - compiled
    """Velocity and acceleration at the step end from d₁ and the step start's d, v, a (see
    GeneralizedAlpha.predict and .correct)."""
    inv = 1.0 / (beta * h * h)
    for i in range(d1.size):
        d_pred = d[i] + h * v[i] + h * h * (0.5 - beta) * a[i]
        v_pred = v[i] + h * (1.0 - gamma) * a[i]
        a1[i] = (d1[i] - d_pred) * inv
        v1[i] = v_pred + gamma * h * a1[i]


@njit(cache=True, boundscheck=False)
def hermite_into(xi, h, shape):  # pragma: no cover - compiled
    """Cubic Hermite shape functions at ξ for (w₀, w₀', w₁, w₁') on an element of length h, into ``shape``."""
    xi2 = xi * xi
    xi3 = xi2 * xi
    shape[0] = 1.0 - 3.0 * xi2 + 2.0 * xi3
    shape[1] = h * (xi - 2.0 * xi2 + xi3)
    shape[2] = 3.0 * xi2 - 2.0 * xi3
    shape[3] = h * (xi3 - xi2)


def hermite(xi: float, h: float) -> np.ndarray:
    """The shape functions of :func:`hermite_into` as a new array (the same compiled arithmetic).

    >>> [float(s) for s in hermite(0.5, 2.0)]
    [0.5, 0.25, 0.5, -0.25]
    """
    shape = np.empty(4)
    hermite_into(float(xi), float(h), shape)
    return shape


@njit(cache=True, boundscheck=False)
def _reduced_solve(slack, ns, touching, tension0, contact_coupling, dropper_coupling, wire_compliance,
                   wire0, head_free, head_compliance, w, kd, kc, correction):  # pragma: no cover - compiled
    """Solve the reduced system for the slack droppers' corrections (into ``correction``) and the
    contact force (returned): c_j + k_d t_j(c, f) = 0 for the slack droppers, f = k_c (z_head − z_wire)."""
    if ns == 0:  # the usual case: a scalar equation for the contact force, or nothing
        if not touching:
            return 0.0
        return kc * (head_free - wire0) / (1.0 + kc * head_compliance + kc * w * wire_compliance)
    m = ns + (1 if touching else 0)
    a = np.zeros((m, m))
    b = np.zeros(m)
    for p in range(ns):
        for q in range(ns):
            a[p, q] = -kd * w * dropper_coupling[slack[p], slack[q]]
        a[p, p] += 1.0
        b[p] = -tension0[slack[p]]
    if touching:
        a[ns, ns] = 1.0 + kc * head_compliance + kc * w * wire_compliance
        b[ns] = kc * (head_free - wire0)
        for p in range(ns):
            a[p, ns] = -kd * w * contact_coupling[slack[p]]
            a[ns, p] = kc * w * contact_coupling[slack[p]]
    x = np.linalg.solve(a, b)
    for p in range(ns):
        correction[p] = x[p]
    return x[ns] if touching else 0.0


@njit(cache=True, boundscheck=False)
def resolve_contact(d0, top, bottom, preload, kd, dropper_coupling, droppers_linear, element_dofs,
                     element_dropper_coupling, element_self_block, shape, head_free, head_compliance, kc, w,
                     was_touching, max_iterations, slack, ns, correction, scratch, new_slack,
                     result):  # pragma: no cover - compiled
    """The active set of slack droppers and contact within the step, on the reduced system.

    ``slack[:ns]`` holds the slack droppers at the step start on entry and at its end on exit;
    ``correction[:ns]`` their correction forces. Returns the number of slack droppers;
    ``result[:4]`` = (contact force, wire height, head height, active-set iterations or −1 if
    unsettled). ``scratch`` (2, n_droppers) and ``new_slack`` (n_droppers) are work space.
    """
    nd = top.size
    tension0, contact_coupling = scratch[0], scratch[1]
    for j in range(nd):
        tension0[j] = preload[j] + kd * (d0[top[j]] - d0[bottom[j]])
        coupling = 0.0
        for k in range(4):
            coupling += shape[k] * element_dropper_coupling[k, j]
        contact_coupling[j] = coupling
    wire_compliance, wire0 = 0.0, 0.0
    for k in range(4):
        wire0 += shape[k] * d0[element_dofs[k]]
        for m in range(4):
            wire_compliance += shape[k] * element_self_block[k, m] * shape[m]
    if droppers_linear:
        ns = 0
    touching = head_free - wire0 > 0.0 or was_touching
    force, wire, head, iterations = 0.0, wire0, head_free, -1
    for iteration in range(1, max_iterations + 1):
        force = _reduced_solve(slack, ns, touching, tension0, contact_coupling, dropper_coupling, wire_compliance,
                               wire0, head_free, head_compliance, w, kd, kc, correction)
        # A slack dropper's linear tension is minus its correction, so one test covers both
        # droppers going slack and slack droppers pulling again.
        n_new = 0
        if not droppers_linear:
            for j in range(nd):
                t = tension0[j] - kd * w * force * contact_coupling[j]
                for p in range(ns):
                    t -= kd * w * dropper_coupling[j, slack[p]] * correction[p]
                if t < 0.0:
                    new_slack[n_new] = j
                    n_new += 1
        wire = wire0 + w * wire_compliance * force
        for p in range(ns):
            wire += w * contact_coupling[slack[p]] * correction[p]
        head = head_free - head_compliance * force
        new_touching = force > 0.0 if touching else head - wire > 0.0
        same = new_touching == touching and n_new == ns
        for p in range(ns):
            same = same and new_slack[p] == slack[p]
        if same:
            iterations = iteration
            break
        for p in range(n_new):
            slack[p] = new_slack[p]
        ns, touching = n_new, new_touching
    result[0], result[1], result[2], result[3] = force, wire, head, iterations
    return ns


@njit(cache=True, boundscheck=False)
def add_response(d1, weighted_force, shape, first_columns, second_columns, element_window, ns, slack, correction, w,
                 dropper_columns, dropper_windows):  # pragma: no cover - compiled
    """d₁ += w f Σ_k N_k g_k + Σ_slack w c_j g_j: the response to the contact force and the slack
    droppers' corrections (``weighted_force`` = w f), the contact's four columns (``first_columns``,
    ``second_columns``: those of the element's two nodes) in one pass.

    Each column is zero outside its window (:func:`blocksolve.solve_local_into`), so only the
    window is added: ``element_window`` for the element's four, ``dropper_windows[j]`` for g_j.
    """
    if weighted_force != 0.0:  # a zero N_k adds zeros
        w0, w1, w2, w3 = (weighted_force * shape[0], weighted_force * shape[1], weighted_force * shape[2],
                          weighted_force * shape[3])
        g0, g1, g2, g3 = first_columns[0], first_columns[1], second_columns[0], second_columns[1]
        for i in range(element_window[0], element_window[1]):
            d1[i] = d1[i] + w0 * g0[i] + w1 * g1[i] + w2 * g2[i] + w3 * g3[i]
    for p in range(ns):
        j = slack[p]
        weight = w * correction[p]
        column = dropper_columns[j]
        for i in range(dropper_windows[j, 0], dropper_windows[j, 1]):
            d1[i] += weight * column[i]


@njit(cache=True, boundscheck=False)
def element_setup(e, node_x, stagger, static, first_columns, first_window, second_columns, second_window, top,
                  bottom, dofs, geometry, window, dropper_coupling, self_block):  # pragma: no cover - compiled
    """What the reduced system needs of contact-wire element e, into the buffers of
    :class:`catenary_fmu.dynamics._ContactElement` (``dofs``, ``geometry``, ``window``,
    ``dropper_coupling``, ``self_block``: see there), from the columns g_k of its two nodes and
    their windows.

    b_j · g_k is read from a column only inside its window (outside it is zero): a column is
    mostly far from the cache, and 90 droppers' reads from memory would cost more than the rest.
    """
    first, second = DOFS_PER_NODE * e, DOFS_PER_NODE * (e + 1)
    dofs[0], dofs[1] = first + CONTACT_W, first + CONTACT_WSLOPE
    dofs[2], dofs[3] = second + CONTACT_W, second + CONTACT_WSLOPE
    x0 = node_x[e]
    geometry[0], geometry[1], geometry[2], geometry[3] = x0, node_x[e + 1] - x0, stagger[e], stagger[e + 1]
    for k in range(4):
        dofs[4 + k] = dofs[k] + (CONTACT_V - CONTACT_W)
        geometry[4 + k] = static[dofs[k]]
    window[0], window[1] = min(first_window[0], second_window[0]), max(first_window[1], second_window[1])
    _column_couplings(first_columns, first_window, top, bottom, dofs, 0, dropper_coupling, self_block)
    _column_couplings(second_columns, second_window, top, bottom, dofs, 2, dropper_coupling, self_block)


@njit(cache=True, boundscheck=False)
def _column_couplings(columns, window, top, bottom, dofs, row, dropper_coupling,
                      self_block):  # pragma: no cover - compiled
    """Rows ``row``, ``row`` + 1 of :func:`element_setup`'s couplings, from one node's two columns."""
    start, end = window[0], window[1]
    for k in range(2):
        for j in range(top.size):
            t, b = top[j], bottom[j]
            inside = start <= t and t < end and start <= b and b < end
            dropper_coupling[row + k, j] = columns[k, b] - columns[k, t] if inside else 0.0
        for m in range(4):
            self_block[row + k, m] = columns[k, dofs[m]]


@njit(cache=True, boundscheck=False)
def element_of(node_x, x_track):  # pragma: no cover - compiled
    """The element under ``x_track`` (as :meth:`catenary_fmu.geometry.Layout.element_at`: the
    first or last beyond the line's ends)."""
    return min(max(np.searchsorted(node_x, x_track, side="right") - 1, 0), node_x.size - 2)


@njit(cache=True, boundscheck=False)
def _start_load(load, node_x, ns, slack, correction, top, bottom, contact_force, contact_x, shape,
                out):  # pragma: no cover - compiled
    """The load at the step start (for α_f ≠ 0): ``load`` plus the slack droppers' corrections and
    the contact force at ``contact_x``, into ``out``."""
    out[:] = 0.0
    for p in range(ns):
        out[bottom[slack[p]]] += correction[p]
    for p in range(ns):
        out[top[slack[p]]] += -correction[p]
    if contact_force != 0.0:
        e = element_of(node_x, contact_x)
        length = node_x[e + 1] - node_x[e]
        hermite_into((contact_x - node_x[e]) / length, length, shape)
        first, second = DOFS_PER_NODE * e, DOFS_PER_NODE * (e + 1)
        dofs = (first + CONTACT_W, first + CONTACT_WSLOPE, second + CONTACT_W, second + CONTACT_WSLOPE)
        for k in range(4):
            out[dofs[k]] += contact_force * shape[k]
    for i in range(out.size):
        out[i] = out[i] + load[i]


class Floats(IntEnum):
    """The float64 fields of :func:`step`'s packed constants and work space (:class:`packing.Packed`,
    filled by :class:`catenary_fmu.dynamics.CatenaryDynamics`)."""
    COEFFICIENTS = 0        # (h, β, γ, α_m, α_f, c_m, c_c, c_k, a_R, b_R), see predict_rhs
    STIFFNESSES = auto()    # (dropper stiffness k_d, contact stiffness k_c)
    LOAD = auto()           # the constant load (gravity, tensions)
    MASS_PAIRS = auto()     # the mass matrix in chain storage: Chains.pairs, .previous, .point_values
    MASS_PREVIOUS = auto()
    MASS_VALUES = auto()
    STIFFNESS_PAIRS = auto()  # the stiffness matrix, the same
    STIFFNESS_PREVIOUS = auto()
    STIFFNESS_VALUES = auto()
    NODE_X = auto()         # the node positions along the track
    LOWER = auto()          # the factors of K_eff, BlockTridiagonal.factors (but its last, Integers.CROSS)
    DIAG_INV = auto()
    UPPER = auto()
    LOWER_CROSS = auto()
    DIAG_INV_CROSS = auto()
    UPPER_CROSS = auto()
    PRELOAD = auto()        # the droppers' static tensions
    DROPPER_COLUMNS = auto()  # g_j = K_eff⁻¹ b_j, (n_droppers, n), zero outside Integers.DROPPER_WINDOWS
    DROPPER_COUPLING = auto()  # b_i · g_j
    OPERANDS = auto()       # work space: the products' operands (4, n + 2 PAD)
    RHS = auto()            # r, and in place the forward sweep over it (kept: the last prediction's)
    START_LOAD = auto()     # the load at the step start (α_f ≠ 0)
    SCRATCH = auto()        # the active set's (2, n_droppers)
    CORRECTION = auto()     # the slack droppers' corrections (in and out)
    SHAPE = auto()          # shape functions at the contact point
    RESULT = auto()         # (contact force, wire height, head height, iterations or −1, uplift, lateral position)
    NODE_COLUMNS = auto()   # K_eff⁻¹ e of the last contact-wire nodes' w and w', (slots, 2, n)
    ELEMENT_GEOMETRY = auto()  # the contact element's, see step
    ELEMENT_DROPPER_COUPLING = auto()
    ELEMENT_SELF_BLOCK = auto()
    STAGGER = auto()        # the contact wire's stagger at every node
    STATIC_SHAPE = auto()   # the static displacement without pantograph
    UNIT_LOAD = auto()      # work space of enter_element's local solves: zero between them


class Integers(IntEnum):
    """The int64 fields of :func:`step`'s packed constants and work space."""
    SETTINGS = 0            # (droppers linear: 0 or 1, most active-set iterations)
    MASS_START = auto()     # Chains.point_start, .point_rows, .point_cols of the mass matrix
    MASS_ROWS = auto()
    MASS_COLS = auto()
    STIFFNESS_START = auto()  # and of the stiffness matrix
    STIFFNESS_ROWS = auto()
    STIFFNESS_COLS = auto()
    CROSS = auto()          # the last of BlockTridiagonal.factors
    TOP = auto()            # the droppers' unknowns on the messenger and the contact wire
    BOTTOM = auto()
    DROPPER_WINDOWS = auto()  # (n_droppers, 2)
    SLACK = auto()          # work space: the slack droppers (in and out), and the active set's
    NEW_SLACK = auto()
    ELEMENT_DOFS = auto()   # the contact element's unknowns, see step
    ELEMENT_WINDOW = auto()
    ELEMENT_SLOTS = auto()  # its two nodes' slots of Floats.NODE_COLUMNS
    NODE_WINDOWS = auto()   # (slots, 2): where each slot's two columns may be non-zero, [start, end)
    SLOT_NODES = auto()     # the node whose columns each slot holds (−1: none yet)
    SLOT_USES = auto()      # when each slot was last asked for (a count: the least is evicted first)


@njit(cache=True, inline="always")
def _factors(floats, float_layout, integers, integer_layout):  # pragma: no cover - compiled
    """The factors of K_eff in the packed buffers, as :meth:`blocksolve.BlockTridiagonal.factors` gives them."""
    return (blocks(floats, float_layout, Floats.LOWER), blocks(floats, float_layout, Floats.DIAG_INV),
            blocks(floats, float_layout, Floats.UPPER), blocks(floats, float_layout, Floats.LOWER_CROSS),
            blocks(floats, float_layout, Floats.DIAG_INV_CROSS), blocks(floats, float_layout, Floats.UPPER_CROSS),
            vector(integers, integer_layout, Integers.CROSS))


@njit(cache=True, boundscheck=False)
def step(d, v, a, contact_force, contact_x, predict, ns, x_contact, head_free, head_compliance, floats, float_layout,
         integers, integer_layout, d1, v1, a1):  # pragma: no cover - compiled
    """One whole time step of the catenary (see :meth:`catenary_fmu.dynamics.CatenaryDynamics.step`).

    From the state (d, v, a; ``ns`` slack droppers, in ``Integers.SLACK`` with their corrections
    in ``Floats.CORRECTION``, overwritten with the new ones; its contact force at ``contact_x``):
    if ``predict``, the right-hand side into ``Floats.RHS`` and the solve's forward sweep over it,
    in place (else that of the state is there already); the solve (its backward sweep) with
    every dropper linear and no contact into ``d1``; the active set on the reduced system and its
    response added to ``d1``; ``v1``, ``a1``. Everything else is in the packed buffers
    ``floats`` and ``integers`` (fields :class:`Floats`, :class:`Integers`; two arguments for
    some fifty arrays: see :mod:`catenary_fmu.packing`). The contact element under ``x_contact``:
    ``Integers.ELEMENT_DOFS`` = the contact wire's (w₀, w₀', w₁, w₁') then (v₀, v₀', v₁, v₁'),
    ``Floats.ELEMENT_GEOMETRY`` = (x₀, length, stagger₀, stagger₁, static heights at the four w
    unknowns), its nodes' columns the slots ``Integers.ELEMENT_SLOTS`` of ``Floats.NODE_COLUMNS``
    and ``Integers.ELEMENT_WINDOW`` their window, as :func:`add_response` takes them. Returns the
    number of slack droppers; ``Floats.RESULT`` = (contact force, wire height, head height,
    iterations or −1 if unsettled, uplift, lateral position).
    """
    coefficients = vector(floats, float_layout, Floats.COEFFICIENTS)
    stiffnesses = vector(floats, float_layout, Floats.STIFFNESSES)
    kd, kc = stiffnesses[0], stiffnesses[1]
    load = vector(floats, float_layout, Floats.LOAD)
    mass = (matrix(floats, float_layout, Floats.MASS_PAIRS), matrix(floats, float_layout, Floats.MASS_PREVIOUS),
            vector(integers, integer_layout, Integers.MASS_START), vector(integers, integer_layout, Integers.MASS_ROWS),
            vector(integers, integer_layout, Integers.MASS_COLS), vector(floats, float_layout, Floats.MASS_VALUES))
    stiffness = (matrix(floats, float_layout, Floats.STIFFNESS_PAIRS),
                 matrix(floats, float_layout, Floats.STIFFNESS_PREVIOUS),
                 vector(integers, integer_layout, Integers.STIFFNESS_START),
                 vector(integers, integer_layout, Integers.STIFFNESS_ROWS),
                 vector(integers, integer_layout, Integers.STIFFNESS_COLS),
                 vector(floats, float_layout, Floats.STIFFNESS_VALUES))
    node_x = vector(floats, float_layout, Floats.NODE_X)
    lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross = _factors(floats, float_layout, integers,
                                                                                       integer_layout)
    settings = vector(integers, integer_layout, Integers.SETTINGS)
    droppers_linear, max_iterations = settings[0] != 0, settings[1]
    top, bottom = vector(integers, integer_layout, Integers.TOP), vector(integers, integer_layout, Integers.BOTTOM)
    preload = vector(floats, float_layout, Floats.PRELOAD)
    dropper_columns = matrix(floats, float_layout, Floats.DROPPER_COLUMNS)
    dropper_coupling = matrix(floats, float_layout, Floats.DROPPER_COUPLING)
    dropper_windows = matrix(integers, integer_layout, Integers.DROPPER_WINDOWS)
    work, rhs = matrix(floats, float_layout, Floats.OPERANDS), vector(floats, float_layout, Floats.RHS)
    start_load, scratch = vector(floats, float_layout, Floats.START_LOAD), matrix(floats, float_layout, Floats.SCRATCH)
    slack, new_slack = vector(integers, integer_layout, Integers.SLACK), vector(integers, integer_layout,
                                                                               Integers.NEW_SLACK)
    correction, shape = vector(floats, float_layout, Floats.CORRECTION), vector(floats, float_layout, Floats.SHAPE)
    result = vector(floats, float_layout, Floats.RESULT)
    node_columns, slots = cube(floats, float_layout, Floats.NODE_COLUMNS), vector(integers, integer_layout,
                                                                                  Integers.ELEMENT_SLOTS)
    first_columns, second_columns = node_columns[slots[0]], node_columns[slots[1]]
    element_dofs = vector(integers, integer_layout, Integers.ELEMENT_DOFS)
    element_window = vector(integers, integer_layout, Integers.ELEMENT_WINDOW)
    element_geometry = vector(floats, float_layout, Floats.ELEMENT_GEOMETRY)
    element_dropper_coupling = matrix(floats, float_layout, Floats.ELEMENT_DROPPER_COUPLING)
    element_self_block = matrix(floats, float_layout, Floats.ELEMENT_SELF_BLOCK)

    h, beta, gamma, alpha_f, w = coefficients[0], coefficients[1], coefficients[2], coefficients[4], coefficients[7]
    if predict:
        load_old = load
        if alpha_f != 0.0:
            _start_load(load, node_x, ns, slack, correction, top, bottom, contact_force, contact_x, shape,
                        start_load)
            load_old = start_load
        predict_rhs(d, v, a, load, load_old, coefficients, mass, stiffness, work, rhs)
        forward_into(lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross, rhs, rhs)
    backward_into(lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross, rhs, d1)

    x0, length = element_geometry[0], element_geometry[1]
    xi = (x_contact - x0) / length
    hermite_into(xi, length, shape)
    ns = resolve_contact(d1, top, bottom, preload, kd, dropper_coupling, droppers_linear, element_dofs,
                          element_dropper_coupling, element_self_block, shape, head_free, head_compliance, kc, w,
                          contact_force > 0.0, max_iterations, slack, ns, correction, scratch, new_slack, result)
    add_response(d1, w * result[0], shape, first_columns, second_columns, element_window, ns, slack, correction, w,
                 dropper_columns, dropper_windows)
    correct(d1, d, v, a, beta, gamma, h, v1, a1)

    static = 0.0
    lateral = 0.0
    for k in range(4):
        static += shape[k] * element_geometry[4 + k]
        lateral += shape[k] * d1[element_dofs[4 + k]]
    result[4] = result[1] - static
    result[5] = (1.0 - xi) * element_geometry[2] + xi * element_geometry[3] + lateral
    return ns


@njit(cache=True, boundscheck=False)
def enter_element(x_track, floats, float_layout, integers, integer_layout):  # pragma: no cover - compiled
    """Make the contact-wire element e under ``x_track`` (:func:`element_of`) the contact element
    of :func:`step` (its fields ``ELEMENT_*``), on the packed buffers of :func:`step`; returns its
    bounds (x_e, x_{e+1}) and the number of local solves made.

    Each of the element's two nodes, first then second, gets a slot of ``Floats.NODE_COLUMNS``
    (:func:`_slot_of`: the one holding its columns, else the least recently asked for); a slot
    not holding them is cleared over its old window and gets them, K_eff⁻¹ e for the node's w
    and w' (:func:`blocksolve.solve_local_into`, with ``Floats.UNIT_LOAD`` as the load), their
    two windows' union in ``Integers.NODE_WINDOWS``. Then :func:`element_setup`.
    """
    lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross = _factors(floats, float_layout, integers,
                                                                                       integer_layout)
    node_columns = cube(floats, float_layout, Floats.NODE_COLUMNS)
    node_windows = matrix(integers, integer_layout, Integers.NODE_WINDOWS)
    slot_nodes, slot_uses = vector(integers, integer_layout, Integers.SLOT_NODES), vector(integers, integer_layout,
                                                                                         Integers.SLOT_USES)
    unit, slots = vector(floats, float_layout, Floats.UNIT_LOAD), vector(integers, integer_layout,
                                                                        Integers.ELEMENT_SLOTS)
    node_x = vector(floats, float_layout, Floats.NODE_X)
    e = element_of(node_x, x_track)
    solves = 0
    for k in range(2):
        node = e + k
        slot = _slot_of(node, slot_nodes, slot_uses)
        if slot < 0:  # not held: solved into the slot returned, as −1 − slot
            slot = -1 - slot
            columns, window = node_columns[slot], node_windows[slot]
            columns[:, window[0]:window[1]] = 0.0
            start = end = 0
            for c, component in enumerate((CONTACT_W, CONTACT_WSLOPE)):
                dof = DOFS_PER_NODE * node + component
                unit[dof] = 1.0
                solve_local_into(lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross, unit,
                                 dof // BLOCK, dof // BLOCK, columns[c], window)
                unit[dof] = 0.0
                if c == 0:
                    start, end = window[0], window[1]
            window[0], window[1] = min(start, window[0]), max(end, window[1])
            solves += 2
        slots[k] = slot
    first, second = slots[0], slots[1]
    element_setup(e, node_x, vector(floats, float_layout, Floats.STAGGER),
                  vector(floats, float_layout, Floats.STATIC_SHAPE), node_columns[first], node_windows[first],
                  node_columns[second], node_windows[second], vector(integers, integer_layout, Integers.TOP),
                  vector(integers, integer_layout, Integers.BOTTOM), vector(integers, integer_layout,
                                                                            Integers.ELEMENT_DOFS),
                  vector(floats, float_layout, Floats.ELEMENT_GEOMETRY),
                  vector(integers, integer_layout, Integers.ELEMENT_WINDOW),
                  matrix(floats, float_layout, Floats.ELEMENT_DROPPER_COUPLING),
                  matrix(floats, float_layout, Floats.ELEMENT_SELF_BLOCK))
    return node_x[e], node_x[e + 1], solves


@njit(cache=True, boundscheck=False)
def _slot_of(node, slot_nodes, slot_uses):  # pragma: no cover - compiled
    """The slot holding ``node``'s columns, or −1 − the slot to solve them into (the first never
    used, else the least recently asked for); either way marked as the latest asked for."""
    latest = 0
    for s in range(slot_nodes.size):
        latest = max(latest, slot_uses[s])
    for s in range(slot_nodes.size):
        if slot_nodes[s] == node:
            slot_uses[s] = latest + 1
            return s
    chosen = -1
    for s in range(slot_nodes.size):
        if slot_nodes[s] < 0:
            chosen = s
            break
    if chosen < 0:
        chosen = 0
        for s in range(1, slot_nodes.size):
            if slot_uses[s] < slot_uses[chosen]:
                chosen = s
    slot_nodes[chosen], slot_uses[chosen] = node, latest + 1
    return -1 - chosen
