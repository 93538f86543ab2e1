# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False
"""Python handle on the compiled integration loop (integrator.c).

The loop calls the generated kernel through the ``kc_api`` table that
``kanechain.generated._kernels.api_capsule()`` exports and the ``kc_model``
that a ``Kernel`` packs; this object keeps both and every array the loop reads
or writes alive, and releases the GIL while it integrates.
"""

from cpython.buffer cimport PyBUF_FORMAT, PyBUF_STRIDES, PyBuffer_Release, PyObject_GetBuffer
from cpython.float cimport PyFloat_AsDouble, PyFloat_Check
from cpython.long cimport PyLong_Check
from cpython.mem cimport PyMem_Calloc, PyMem_Free
from cpython.pycapsule cimport PyCapsule_GetPointer
from libc.math cimport lround
from libc.stdint cimport uintptr_t
from libc.string cimport memcpy
from posix.time cimport clock_gettime, timespec, CLOCK_MONOTONIC

import numpy as np

cdef extern from "integrator.h" nogil:
    ctypedef struct kc_model:
        int n_total
        const unsigned char *locked
    ctypedef struct kc_api:
        size_t (*workspace_doubles)(const kc_model *) noexcept nogil
        void (*kinematics)(const kc_model *, double *, const double *, const double *,
                           const double *) noexcept nogil
        void (*mass_props)(const kc_model *, const double *, double *, double *, double *) noexcept nogil
        void (*body_frames)(const kc_model *, const double *, double *) noexcept nogil
        int (*dynamics)(const kc_model *, double *, const double *, const double *, const double *,
                        double *, double *, double *) noexcept nogil
        size_t (*jacobian_workspace_doubles)(const kc_model *) noexcept nogil
    ctypedef struct kc_actuator:
        double u_max, u_min, P_max, Omega_max, f_coulomb, f_static, beta_static, Omega_lc, law
    ctypedef struct kc_hinges:
        const double *k
        const double *c
        const double *u_motor
        const double *rate_bias
        const int *seg_start
        const double *seg_t0
        const double *seg_coef
        const kc_actuator *act
    ctypedef struct kc_piecewise:
        const int *start
        const double *t0
        const double *coef
    ctypedef struct kc_body_load:
        int body
        int F_in_N, T_in_N
        double r_PS_S[3]
        double F[3]
        double T[3]
        double F_cmd[3]
        double T_cmd[3]
    ctypedef struct kc_inputs:
        int has_u_profile
        kc_piecewise u_profile
        int has_hub_profile
        kc_piecewise hub_profile
        double *u_cmd
        double L_cmd[3]
        double F_cmd[3]
        int n_loads
        kc_body_load *loads
        int has_load_profile
        kc_piecewise load_profile
    ctypedef struct kc_layout:
        long hub, body, s, r_s, r_sc, i_sc
    ctypedef struct kc_radau:
        long n_jac, n_lu, n_fev, n_newton
    ctypedef struct kc_sim:
        const kc_api *api
        const kc_model *model
        kc_hinges hinges
        double mu
        int gradient
        kc_layout layout
        double L_B[3]
        double F_N[3]
        int controller
        double K, P
        double sigma_RN[3]
        double ctrl_period
        kc_inputs in_ "in"
        int method
        double dt, duration
        long n_steps
        double last_h
        long out_stride, ctrl_stride
        double rtol, atol
        int watch
        double drift_bound
        double I_scale
        long n_out
        const double *t_out
        double *out_t
        double *out_x
        double *out_aux
        double *out_ref
        double *out_motor
        int *stribeck
        unsigned char *out_locked
        double *out_loads
        double *scratch
        double *jac_scratch
        double *implicit
        int *implicit_ints
        kc_radau radau
        double *ws
        double *u
        double *x
        double t
        long step, rejected, next_row
        double h
        double failed_t
        long pause_step
        double t_pause
        int failed_what
        double failed_change
        double *x
    int KC_RK4, KC_DOPRI5, KC_RADAU5
    int KC_AUX_R_CN, KC_AUX_V_CN, KC_AUX_E_ORB, KC_AUX_H_ORB, KC_AUX_E_ROT, KC_AUX_H_ROT
    int KC_AUX_L_CTRL, KC_AUX_SIGMA_BR, KC_AUX_M_SC, KC_AUX_L_EXT, KC_AUX_F_EXT, KC_AUX_V_GG, KC_AUX_N
    int KC_DONE, KC_MORE, KC_PAUSED, KC_ERR_FACTOR, KC_ERR_NONFINITE, KC_ERR_STEP, KC_ERR_DRIFT
    int KC_ERR_SINGULAR
    int KC_WATCH_E_ORB, KC_WATCH_H_ORB, KC_WATCH_E_ROT, KC_WATCH_H_ROT, KC_LOAD_ROW
    int kc_sim_nx(const kc_sim *s)
    size_t kc_sim_scratch_doubles(const kc_model *m, size_t ws_doubles)
    size_t kc_sim_implicit_doubles(const kc_model *m)
    size_t kc_sim_implicit_ints(const kc_model *m)
    int kc_sim_start(kc_sim *s, const double *x0)
    int kc_sim_advance(kc_sim *s, long max_steps)
    int kc_sim_derivative(kc_sim *s, double t, const double *x, double *xdot)
    void kc_sim_record(kc_sim *s, double t, const double *x, double *x_row, double *aux, double *ref,
                       double *motor)
    int kc_sim_derivative_with(kc_sim *s, double t, const double *x, const double *motor,
                               const double *L_B, const double *F_N, const double *load_row,
                               double *xdot)
    void kc_sim_load_row(kc_sim *s, double t, const double *x, double *row)
    void kc_sim_gravity_parts(kc_sim *s, const double *x, double *parts)
    void kc_sim_set_state(kc_sim *s, const double *x)
    void kc_sim_inputs_changed(kc_sim *s)
    void kc_sim_init(kc_sim *s)
    void kc_motor_command(const kc_sim *s, double t, double *u)
    int kc_sim_jacobian(kc_sim *s, double t, const double *x, double *A, double *B)
    size_t kc_sim_jacobian_doubles(const kc_sim *s)

AUX_N = KC_AUX_N
LOAD_ROW = KC_LOAD_ROW      # per load in a recorded row: F_N, T_N, r_PN_N
# the fields of kc_actuator (actuators.h), in order: one row of ``act`` per DOF
ACTUATOR_FIELDS = ("u_max", "u_min", "P_max", "Omega_max", "f_coulomb", "f_static", "beta_static",
                   "Omega_limit_cycle", "law")
# "implicit" is the documented alias of the implicit method, Radau IIA of order 5
METHODS = {"rk4": KC_RK4, "dopri5": KC_DOPRI5, "radau5": KC_RADAU5, "implicit": KC_RADAU5}
# the columns of a recorded aux row (integrator.h's KC_AUX_* layout), by trajectory field
AUX = dict(r_CN_N=slice(KC_AUX_R_CN, KC_AUX_R_CN + 3), v_CN_N=slice(KC_AUX_V_CN, KC_AUX_V_CN + 3),
           E_orb=KC_AUX_E_ORB, H_orb_N=slice(KC_AUX_H_ORB, KC_AUX_H_ORB + 3), E_rot=KC_AUX_E_ROT,
           H_rot_N=slice(KC_AUX_H_ROT, KC_AUX_H_ROT + 3), L_ctrl_B=slice(KC_AUX_L_CTRL, KC_AUX_L_CTRL + 3),
           sigma_BR=slice(KC_AUX_SIGMA_BR, KC_AUX_SIGMA_BR + 3), m_sc=KC_AUX_M_SC,
           L_ext_B=slice(KC_AUX_L_EXT, KC_AUX_L_EXT + 3), F_ext_N=slice(KC_AUX_F_EXT, KC_AUX_F_EXT + 3), V_gg=KC_AUX_V_GG)
DONE, MORE, PAUSED = KC_DONE, KC_MORE, KC_PAUSED
FACTOR, NONFINITE, DRIFT, SINGULAR = KC_ERR_FACTOR, KC_ERR_NONFINITE, KC_ERR_DRIFT, KC_ERR_SINGULAR
WATCH = {"E_orb": KC_WATCH_E_ORB, "H_orb_N": KC_WATCH_H_ORB, "E_rot": KC_WATCH_E_ROT,
         "H_rot_N": KC_WATCH_H_ROT}
ERRORS = {
    KC_ERR_FACTOR: "a mass matrix could not be factored (singular configuration)",
    KC_ERR_NONFINITE: "the state became NaN or infinite (step too large for this model?)",
    KC_ERR_STEP: "the adaptive step size fell below round-off",
    KC_ERR_DRIFT: "a conserved quantity moved more than the divergence bound per step",
    KC_ERR_SINGULAR: "the implicit integrator's Newton matrix stayed singular while its step was halved",
}


def _arr(a, dtype):
    """Contiguous copy with at least one element, so &a[0] is valid for n_total = 0."""
    a = np.array(a, dtype=dtype)
    if a.size == 0:
        a = np.zeros(1, dtype=dtype)
    return a


cdef void _piecewise(kc_piecewise *pw, object packed, list keep) except *:
    """Point pw at packed = (start, t0, coef) (``scenario.profiles.pack``), kept alive in keep."""
    start, t0, coef = _arr(packed[0], np.intc), _arr(packed[1], float), _arr(packed[2], float)
    keep.extend((start, t0, coef))
    cdef int[::1] st = start
    cdef double[::1] t0v = t0, cv = coef.reshape(-1)
    pw.start = &st[0]
    pw.t0 = &t0v[0]
    pw.coef = &cv[0]


# -- flight software: what a callback gets and returns --------------------------
#
# Extension types rather than dataclasses: the loop makes one FswState per call
# and reads one Command per call, and a frozen dataclass alone costs about as
# much as a quarter of an RK4 step of the paper's panel to build (its fields go
# through object.__setattr__); these are built and read in C.

cdef class Command:
    """Held until the next call.  ``u``: motor torque per hinge (an array of
    n_total, or {dof name: value} changing only those), added to u_motor and
    its profile; ``L_B``: torque about B (B components); ``F_N``: force at B
    (N components); ``locked``: {dof name: bool} to lock or unlock hinges;
    ``loads``: {load name: {"F": 3 numbers, "L": 3 numbers}} (either or
    both), the held command of a scenario's load on a body (``[[load]]``),
    in that load's components, added to its constant and profile.  Fields
    are read-only."""

    cdef readonly object u, L_B, F_N, locked, loads

    def __init__(self, u=None, L_B=None, F_N=None, locked=None, loads=None):
        self.u, self.L_B, self.F_N, self.locked, self.loads = u, L_B, F_N, locked, loads

    def _fields(self):
        return (self.u, self.L_B, self.F_N, self.locked, self.loads)

    def __repr__(self):
        given = [f"{k}={v!r}" for k, v in zip(("u", "L_B", "F_N", "locked", "loads"), self._fields())
                 if v is not None]
        return f"Command({', '.join(given)})"

    def __eq__(self, other):
        if type(other) is not Command:
            return NotImplemented
        return self._fields() == (<Command> other)._fields()

    def __reduce__(self):
        return Command, self._fields()


cdef object _empty = np.empty
cdef object _ndarray = np.ndarray


cdef class FswState:
    """What the flight software sees at time t: ``t``, ``r_BN_N``, ``v_BN_N``,
    ``sigma_BN``, ``omega_BN_B``, ``theta``, ``theta_dot`` (arrays), ``dof_names``,
    ``locked`` (bool per hinge) and ``outputs`` (the component outputs of the
    scenario's [output], one value per key).  The arrays are this call's own
    copy of the state (a later call leaves them as they were); read-only fields."""

    cdef readonly double t
    cdef readonly object dof_names, outputs
    cdef object _x          # the state at the call, then the locked flags (0.0 / 1.0)
    cdef int _n

    def __init__(self, t, r_BN_N, v_BN_N, sigma_BN, omega_BN_B, theta, theta_dot, dof_names, locked,
                 outputs):
        parts = [np.asarray(v, dtype=float).reshape(-1) for v in
                 (r_BN_N, v_BN_N, sigma_BN, omega_BN_B, theta, theta_dot, locked)]
        self.t, self.dof_names, self.outputs = t, dof_names, outputs
        self._n = parts[4].shape[0]
        self._x = np.concatenate(parts)

    @property
    def r_BN_N(self):
        return self._x[0:3]

    @property
    def v_BN_N(self):
        return self._x[3:6]

    @property
    def sigma_BN(self):
        return self._x[6:9]

    @property
    def omega_BN_B(self):
        return self._x[9:12]

    @property
    def theta(self):
        return self._x[12:12 + self._n]

    @property
    def theta_dot(self):
        return self._x[12 + self._n:12 + 2 * self._n]

    @property
    def locked(self):
        return self._x[12 + 2 * self._n:] != 0.0

    def __repr__(self):
        return f"FswState(t={self.t!r}, ...)"


cdef bint _read_vector(object v, double *out, Py_ssize_t n) except -1:
    """The n numbers of a tuple or list of Python numbers, or of a 1-D float64
    array, into out; False (out unspecified) for anything else, which the
    Python reading of a command (``simulation.fsw``) then converts or rejects
    with its one-line error."""
    cdef Py_buffer view
    cdef Py_ssize_t i
    cdef object item
    cdef bint ok
    if type(v) is tuple or type(v) is list:
        if len(v) != n:
            return False
        for i in range(n):
            item = v[i]
            if PyFloat_Check(item) or PyLong_Check(item):
                out[i] = PyFloat_AsDouble(item)
            else:
                return False
        return True
    if type(v) is not _ndarray:
        return False
    PyObject_GetBuffer(v, &view, PyBUF_STRIDES | PyBUF_FORMAT)
    try:
        ok = (view.ndim == 1 and view.shape[0] == n and view.itemsize == 8 and view.strides[0] == 8
              and view.format != NULL and view.format[0] == b'd' and view.format[1] == 0)
        if ok:
            memcpy(out, view.buf, n * sizeof(double))
    finally:
        PyBuffer_Release(&view)
    return ok


cdef class Simulator:
    cdef kc_sim s
    cdef kc_model model         # the kernel's model, with locked flags of our own
    cdef object _keep
    cdef public object out_t, out_x, out_aux, out_ref, out_motor, out_locked, out_loads
    cdef readonly object locked, u_cmd   # changed in place only: the loop points into them
    cdef double[::1] _scratch, _jac_scratch
    cdef double[::1] _implicit
    cdef int[::1] _implicit_ints
    cdef int[::1] _stribeck
    cdef kc_body_load *_loads       # n_loads (at least one), PyMem_Calloc'd
    cdef public int nx, n_total, n_loads
    # flight software (fsw_setup): the callback, what its FswState carries, the Python
    # reading of a command the fast path leaves alone, and a buffer for motor commands
    cdef object _fsw, _fsw_names, _fsw_outputs, _fsw_slow
    cdef double[::1] _fsw_u
    cdef readonly long fsw_calls

    def __cinit__(self, kernel, capsule, *, k, c, u_motor, rate_bias, seg_start, seg_t0,
                  seg_coef, act, double mu, L_B, F_N, int controller, double K, double P, sigma_RN,
                  double ctrl_period, int method, double dt, double duration, long n_steps,
                  double last_h, long out_stride, long ctrl_stride, double rtol, double atol,
                  t_out, u_profile=None, hub_profile=None, bint gradient=False, layout=None,
                  int watch=0, double drift_bound=0.0, double I_scale=0.0, loads=(),
                  load_profile=None):
        cdef const kc_api *api = <const kc_api *> PyCapsule_GetPointer(capsule, "kanechain.kc_api")
        cdef uintptr_t ptr = <uintptr_t> kernel.model_ptr()
        self.s.api = api
        self.model = (<const kc_model *> ptr)[0]
        n = self.model.n_total
        # locked flags the loop may change (lock events), starting as the kernel's
        self.locked = np.zeros(max(n, 1), dtype=np.uint8)
        if self.model.locked != NULL:
            for i in range(n):
                self.locked[i] = self.model.locked[i]
        cdef unsigned char[::1] lk = self.locked
        self.model.locked = &lk[0]
        self.s.model = &self.model
        self.u_cmd = np.zeros(max(n, 1))
        cdef double[::1] uc = self.u_cmd
        self.s.in_.u_cmd = &uc[0]
        for i in range(3):
            self.s.in_.L_cmd[i] = 0.0
            self.s.in_.F_cmd[i] = 0.0
        self.s.pause_step = 0
        self.s.t_pause = 0.0
        self.n_total = n
        self.nx = kc_sim_nx(&self.s)
        arrays = dict(k=_arr(k, float), c=_arr(c, float), u_motor=_arr(u_motor, float),
                      rate_bias=_arr(rate_bias, float), seg_start=_arr(seg_start, np.intc),
                      seg_t0=_arr(seg_t0, float), seg_coef=_arr(seg_coef, float),
                      t_out=_arr(t_out, float))
        for name in ("k", "c", "u_motor", "rate_bias"):
            if arrays[name].size < max(n, 1):
                raise ValueError(f"{name}: expected {n} entries")
        if act is not None:
            act = np.ascontiguousarray(act, dtype=float)
            if act.shape != (n, len(ACTUATOR_FIELDS)):
                raise ValueError(f"act: expected shape ({n}, {len(ACTUATOR_FIELDS)})")
            arrays["act"] = _arr(act, float)
        profile_arrays = []
        self.s.in_.has_u_profile = u_profile is not None
        if u_profile is not None:
            _piecewise(&self.s.in_.u_profile, u_profile, profile_arrays)
        self.s.in_.has_hub_profile = hub_profile is not None
        if hub_profile is not None:
            _piecewise(&self.s.in_.hub_profile, hub_profile, profile_arrays)
        # loads on bodies: (body index or -1, F in N, T in N, r_PS_S, F, T) each
        self.n_loads = len(loads)
        self._loads = <kc_body_load *> PyMem_Calloc(max(self.n_loads, 1), sizeof(kc_body_load))
        if self._loads == NULL:
            raise MemoryError()
        for k, (body, F_in_N, T_in_N, r_PS_S, F, T) in enumerate(loads):
            if not -1 <= body < n:
                raise ValueError(f"loads[{k}]: no body {body}")
            self._loads[k].body = body
            self._loads[k].F_in_N = F_in_N
            self._loads[k].T_in_N = T_in_N
            for i in range(3):
                self._loads[k].r_PS_S[i] = r_PS_S[i]
                self._loads[k].F[i] = F[i]
                self._loads[k].T[i] = T[i]
                self._loads[k].F_cmd[i] = 0.0
                self._loads[k].T_cmd[i] = 0.0
        self.s.in_.n_loads = self.n_loads
        self.s.in_.loads = self._loads
        self.s.in_.has_load_profile = load_profile is not None
        if load_profile is not None:
            _piecewise(&self.s.in_.load_profile, load_profile, profile_arrays)
        self._keep = (kernel, capsule, arrays, profile_arrays)
        cdef double[::1] k_ = arrays["k"], c_ = arrays["c"], um = arrays["u_motor"]
        cdef double[::1] rb = arrays["rate_bias"], st0 = arrays["seg_t0"]
        cdef double[::1] sc = arrays["seg_coef"].reshape(-1), to = arrays["t_out"]
        cdef int[::1] ss = arrays["seg_start"]
        self.s.hinges.k = &k_[0]
        self.s.hinges.c = &c_[0]
        self.s.hinges.u_motor = &um[0]
        self.s.hinges.rate_bias = &rb[0]
        self.s.hinges.seg_start = &ss[0]
        self.s.hinges.seg_t0 = &st0[0]
        self.s.hinges.seg_coef = &sc[0]
        cdef double[:, ::1] ac
        if act is not None and n > 0:
            ac = arrays["act"]
            self.s.hinges.act = <const kc_actuator *> &ac[0, 0]
        else:
            self.s.hinges.act = NULL
        self._stribeck = np.zeros(max(n, 1), dtype=np.intc)
        self.s.stribeck = &self._stribeck[0]
        self.s.mu = mu
        self.s.gradient = gradient
        if (gradient or self.n_loads) and layout is None:
            raise ValueError("the gravity gradient and body loads need the workspace layout")
        if layout is not None:   # the gradient, body loads and the Jacobian's gravity read the bodies' places
            (self.s.layout.hub, self.s.layout.body, self.s.layout.s, self.s.layout.r_s,
             self.s.layout.r_sc, self.s.layout.i_sc) = layout
        for i in range(3):
            self.s.L_B[i] = L_B[i]
            self.s.F_N[i] = F_N[i]
            self.s.sigma_RN[i] = sigma_RN[i]
        self.s.controller = controller
        self.s.K = K
        self.s.P = P
        self.s.ctrl_period = ctrl_period
        self.s.method = method
        self.s.dt = dt
        self.s.duration = duration
        self.s.n_steps = n_steps
        self.s.last_h = last_h
        self.s.out_stride = out_stride
        self.s.ctrl_stride = ctrl_stride
        self.s.rtol = rtol
        self.s.atol = atol
        self.s.watch = watch
        self.s.drift_bound = drift_bound
        self.s.I_scale = I_scale
        K_rows = len(t_out)
        self.s.n_out = K_rows
        self.s.t_out = &to[0]
        self.out_t = np.zeros(max(K_rows, 1))
        self.out_x = np.zeros((max(K_rows, 1), self.nx))
        self.out_aux = np.zeros((max(K_rows, 1), KC_AUX_N))
        self.out_ref = np.zeros((max(K_rows, 1), max(2 * n, 1)))
        self.out_motor = np.zeros((max(K_rows, 1), max(2 * n, 1)))
        self.out_locked = np.zeros((max(K_rows, 1), max(n, 1)), dtype=np.uint8)
        cdef unsigned char[:, ::1] ol = self.out_locked
        self.s.out_locked = &ol[0, 0]
        self.out_loads = np.zeros((max(K_rows, 1), max(self.n_loads, 1), KC_LOAD_ROW))
        cdef double[:, :, ::1] old_ = self.out_loads
        self.s.out_loads = &old_[0, 0, 0]
        cdef double[::1] ot = self.out_t
        cdef double[:, ::1] ox = self.out_x, oa = self.out_aux, orf = self.out_ref
        cdef double[:, ::1] om = self.out_motor
        self.s.out_t = &ot[0]
        self.s.out_x = &ox[0, 0]
        self.s.out_aux = &oa[0, 0]
        self.s.out_ref = &orf[0, 0]
        self.s.out_motor = &om[0, 0]
        self._scratch = np.zeros(kc_sim_scratch_doubles(self.s.model, api.workspace_doubles(self.s.model)))
        self.s.scratch = &self._scratch[0]
        self.s.implicit = NULL
        self.s.implicit_ints = NULL
        if method == KC_RADAU5:  # the Jacobian and Newton matrices, only for the implicit method
            self._implicit = np.zeros(kc_sim_implicit_doubles(self.s.model))
            self._implicit_ints = np.zeros(kc_sim_implicit_ints(self.s.model), dtype=np.intc)
            self.s.implicit = &self._implicit[0]
            self.s.implicit_ints = &self._implicit_ints[0]
        kc_sim_init(&self.s)
        self._jac_scratch = np.zeros(kc_sim_jacobian_doubles(&self.s))
        self.s.jac_scratch = &self._jac_scratch[0]

    def __dealloc__(self):
        PyMem_Free(self._loads)

    def start(self, x0):
        cdef double[::1] x = np.array(x0, dtype=float)
        if x.shape[0] != self.nx:
            raise ValueError(f"x0: expected {self.nx} numbers")
        return kc_sim_start(&self.s, &x[0])

    def advance(self, long max_steps=0):
        """Integrate at most max_steps steps (0: to the end); DONE, MORE or an error code."""
        cdef int rc
        with nogil:
            rc = kc_sim_advance(&self.s, max_steps)
        return rc

    def derivative(self, double t, x):
        """xdot at (t, x) exactly as a stage of the loop computes it."""
        cdef double[::1] xv = np.array(x, dtype=float)
        out = np.zeros(self.nx)
        cdef double[::1] o = out
        if xv.shape[0] != self.nx:
            raise ValueError(f"x: expected {self.nx} numbers")
        rc = kc_sim_derivative(&self.s, t, &xv[0], &o[0])
        if rc:
            raise RuntimeError(ERRORS.get(rc, f"error {rc}"))
        return out

    def jacobian(self, double t, x):
        """(A, B): the exact Jacobians of ``derivative(t, x)`` with respect to the state and to the
        inputs (L_B, F_N, every hinge's applied motor torque); kc_sim_jacobian, integrator.h."""
        cdef double[::1] xv = np.array(x, dtype=float)
        if xv.shape[0] != self.nx:
            raise ValueError(f"x: expected {self.nx} numbers")
        A = np.zeros((self.nx, self.nx))
        B = np.zeros((self.nx, 6 + self.n_total))
        cdef double[:, ::1] Av = A, Bv = B
        cdef int rc
        with nogil:
            rc = kc_sim_jacobian(&self.s, t, &xv[0], &Av[0, 0], &Bv[0, 0])
        if rc:
            raise RuntimeError(ERRORS.get(rc, f"error {rc}"))
        return A, B

    def record(self, double t, x):
        """(state row, aux row, reference row, motor row) of the trajectory at (t, x)."""
        cdef double[::1] xv = np.array(x, dtype=float)
        row = np.zeros(self.nx)
        aux = np.zeros(KC_AUX_N)
        ref = np.zeros(max(2 * self.n_total, 1))
        motor = np.zeros(max(2 * self.n_total, 1))
        cdef double[::1] r = row, a = aux, f = ref, mo = motor
        kc_sim_record(&self.s, t, &xv[0], &r[0], &a[0], &f[0], &mo[0])
        return row, aux, ref[:2 * self.n_total], motor[:2 * self.n_total]

    # -- flight software and events: pause, commands, locks, state -------------

    def pause_at(self, long step, double t):
        """Stop advance() (status PAUSED) once the loop reaches step (rk4) or
        time t (dopri5); 0 clears the pause."""
        self.s.pause_step = step
        self.s.t_pause = t

    # -- the flight-software call path (simulation.fsw) ------------------------
    #
    # One call: the state is copied once into a fresh array that the FswState
    # hands out as views, the callback runs, and a Command of numbers (tuples,
    # lists or float64 arrays of the right length) goes straight into the held
    # commands; anything else (dicts, locks, loads, other array types, errors)
    # goes to the Python reading, which converts or rejects it.  Between calls
    # the loop integrates in C without returning to Python (advance_fsw).

    def fsw_setup(self, fsw, dof_names, outputs, slow_apply):
        """``fsw(t, state)`` the callback; ``outputs(sm, x)`` the component outputs at the
        current time (or None); ``slow_apply(sm, command)`` applies what the fast path does not
        (given this simulator at each call: kept here, it would make a reference cycle)."""
        self._fsw, self._fsw_names, self._fsw_outputs, self._fsw_slow = fsw, tuple(dof_names), outputs, slow_apply
        self._fsw_u = np.zeros(max(self.n_total, 1))
        self.fsw_calls = 0

    def fsw_call(self):
        """One flight-software call at the current time, its command applied and held."""
        self._fsw_call()

    cdef int _fsw_call(self) except -1:
        cdef int nx = self.nx, n = self.n_total, i
        cdef Py_buffer view
        snap = _empty(nx + n)
        PyObject_GetBuffer(snap, &view, PyBUF_STRIDES)
        cdef double *p = <double *> view.buf
        memcpy(p, self.s.x, nx * sizeof(double))
        for i in range(n):
            p[nx + i] = self.model.locked[i]
        PyBuffer_Release(&view)
        cdef FswState state = FswState.__new__(FswState)
        state.t = self.s.t
        state._x = snap
        state._n = n
        state.dof_names = self._fsw_names
        state.outputs = {} if self._fsw_outputs is None else self._fsw_outputs(self, snap[:nx])
        cmd = self._fsw(self.s.t, state)
        self.fsw_calls += 1
        if cmd is not None and not self._fsw_apply(cmd):
            self._fsw_slow(self, cmd)
        kc_sim_inputs_changed(&self.s)
        return 0

    cdef bint _fsw_apply(self, object cmd) except -1:
        """Apply a Command of u, L_B and F_N given as numbers; False (nothing changed) otherwise."""
        if type(cmd) is not Command:
            return False
        cdef Command c = <Command> cmd
        if c.locked is not None or c.loads is not None:
            return False
        cdef double L[3]
        cdef double F[3]
        cdef int n = self.n_total
        if c.u is not None and not _read_vector(c.u, &self._fsw_u[0], n):
            return False
        if c.L_B is not None and not _read_vector(c.L_B, L, 3):
            return False
        if c.F_N is not None and not _read_vector(c.F_N, F, 3):
            return False
        if c.u is not None:
            memcpy(self.s.in_.u_cmd, &self._fsw_u[0], n * sizeof(double))
        if c.L_B is not None:
            memcpy(self.s.in_.L_cmd, L, 3 * sizeof(double))
        if c.F_N is not None:
            memcpy(self.s.in_.F_cmd, F, 3 * sizeof(double))
        return True

    def advance_fsw(self, double period, double t_limit, bint final, double tol):
        """Integrate, calling the flight software at fsw_calls * period (landing on it: the
        step count with rk4, the time otherwise), while that is before t_limit - tol;
        then stop there (PAUSED: the caller's pause, an event) or, when ``final``,
        integrate to the end.  DONE, PAUSED or an error status."""
        cdef int rc
        cdef double tk
        while True:
            tk = self.fsw_calls * period
            if tk >= t_limit - tol:
                if not final:
                    return KC_PAUSED
                self.s.pause_step = 0
                self.s.t_pause = 0.0
            elif self.s.method == KC_RK4:
                self.s.pause_step = lround(tk / self.s.dt)
                self.s.t_pause = 0.0
            else:
                self.s.pause_step = 0
                self.s.t_pause = tk
            with nogil:
                rc = kc_sim_advance(&self.s, 0)
            if rc != KC_PAUSED:
                return rc
            self._fsw_call()

    def set_commands(self, u=None, L_B=None, F_N=None):
        """Held commands from now on: motor torque per hinge (added to u_motor and
        its profile), torque about B (B components), force at B (N components)."""
        cdef int i
        if u is not None:
            self.u_cmd[:self.n_total] = u
        if L_B is not None:
            for i in range(3):
                self.s.in_.L_cmd[i] = L_B[i]
        if F_N is not None:
            for i in range(3):
                self.s.in_.F_cmd[i] = F_N[i]

    def set_load_command(self, int k, F=None, T=None):
        """Held command of load k from now on (in the load's components), added
        to its constant and profile."""
        if not 0 <= k < self.n_loads:
            raise IndexError(f"no load {k}")
        cdef int i
        for i in range(3):
            if F is not None:
                self._loads[k].F_cmd[i] = F[i]
            if T is not None:
                self._loads[k].T_cmd[i] = T[i]

    def load_row(self, double t, x):
        """The body loads at (t, x) as recorded: (n_loads, 9), per load F_N, T_N, r_PN_N."""
        cdef double[::1] xv = np.array(x, dtype=float)
        row = np.zeros((max(self.n_loads, 1), KC_LOAD_ROW))
        cdef double[:, ::1] r = row
        kc_sim_load_row(&self.s, t, &xv[0], &r[0, 0])
        return row[:self.n_loads]

    def set_state(self, x):
        """Replace the current state (at the current time)."""
        cdef double[::1] xv = np.array(x, dtype=float)
        if xv.shape[0] != self.nx:
            raise ValueError(f"x: expected {self.nx} numbers")
        kc_sim_set_state(&self.s, &xv[0])

    def inputs_changed(self):
        """After set_commands, set_state or a change of ``locked`` at the current
        time: the loop recomputes its derivative, a row at this time is rewritten."""
        kc_sim_inputs_changed(&self.s)

    def motor_command(self, double t):
        """The motor command of every hinge at t (u_motor + profile + held command)."""
        out = np.zeros(max(self.n_total, 1))
        cdef double[::1] o = out
        kc_motor_command(&self.s, t, &o[0])
        return out

    @property
    def x(self):
        """A copy of the current state."""
        cdef double *p = self.s.x
        return np.asarray(<double[:self.nx]> p).copy()

    def derivative_with(self, double t, x, u_motor, L_B, F_N, load_row=None):
        """xdot at (t, x) with the applied motor torques, hub loads and body loads
        (``load_row`` as ``load_row()`` gives it; None: at t) given (a recorded row's)."""
        cdef double[::1] xv = np.array(x, dtype=float)
        cdef double[::1] um = _arr(u_motor, float), L = np.array(L_B, float), F = np.array(F_N, float)
        cdef double[::1] lr = _arr(load_row if load_row is not None else (), float).reshape(-1)
        out = np.zeros(self.nx)
        cdef double[::1] o = out
        rc = kc_sim_derivative_with(&self.s, t, &xv[0], &um[0], &L[0], &F[0],
                                    &lr[0] if load_row is not None else NULL, &o[0])
        if rc:
            raise RuntimeError(ERRORS.get(rc, f"error {rc}"))
        return out

    def workspace_rows(self, t, X, U, L, F, locked, long hub_doubles, long body_doubles,
                       slots, bint dynamics, loads=None):
        """For each row k of (t, X): the kernel's workspace after the loop's
        derivative at that row (with its motor commands U[k], hub loads L[k],
        F[k], body loads loads[k] (as recorded; None: none) and locked flags)
        or after kinematics alone (dynamics false):
        per body the slots (offset, size) of its block, concatenated, as
        (K, n_total, sum of sizes), the hub block (K, hub_doubles) and the
        state derivatives (K, nx)."""
        cdef double[:, ::1] Xv = np.ascontiguousarray(X, dtype=float)
        cdef double[:, ::1] Uv = np.ascontiguousarray(U, dtype=float).reshape(len(t), -1)
        cdef double[:, ::1] Lv = np.ascontiguousarray(L, dtype=float)
        cdef double[:, ::1] Fv = np.ascontiguousarray(F, dtype=float)
        cdef unsigned char[:, ::1] lk = np.ascontiguousarray(locked, dtype=np.uint8).reshape(len(t), -1)
        cdef double[:, ::1] ldv = (np.ascontiguousarray(loads, dtype=float).reshape(len(t), -1)
                                   if loads is not None and self.n_loads else np.zeros((len(t), 1)))
        cdef bint with_loads = loads is not None and self.n_loads > 0
        cdef double[::1] tv = np.ascontiguousarray(t, dtype=float)
        cdef long K = Xv.shape[0], n = self.n_total, nx = self.nx
        cdef long width = sum(slot[1] for slot in slots)
        cdef long[::1] off = np.array([slot[0] for slot in slots], dtype=np.int_)
        cdef long[::1] sz = np.array([slot[1] for slot in slots], dtype=np.int_)
        out = np.zeros((K, n, width))
        hub = np.zeros((K, hub_doubles))
        xdot = np.zeros((K, nx))
        cdef double[:, :, ::1] o = out
        cdef double[:, ::1] xd = xdot, hv = hub
        cdef long k, i, j, c, col
        cdef const double *b
        cdef unsigned char *own = <unsigned char *> self.model.locked
        saved = self.locked.copy()
        try:
            for k in range(K):
                for i in range(n):
                    own[i] = lk[k, i]
                if dynamics:
                    rc = kc_sim_derivative_with(&self.s, tv[k], &Xv[k, 0], &Uv[k, 0], &Lv[k, 0],
                                                &Fv[k, 0], &ldv[k, 0] if with_loads else NULL,
                                                &xd[k, 0])
                    if rc:
                        raise RuntimeError(ERRORS.get(rc, f"error {rc}"))
                else:
                    self.s.api.kinematics(self.s.model, self.s.ws, &Xv[k, 9], &Xv[k, 12], &Xv[k, 12 + n])
                for j in range(hub_doubles):
                    hv[k, j] = self.s.ws[j]
                for i in range(n):
                    b = self.s.ws + hub_doubles + i * body_doubles
                    col = 0
                    for j in range(off.shape[0]):
                        for c in range(sz[j]):
                            o[k, i, col] = b[off[j] + c]
                            col += 1
        finally:
            self.locked[:] = saved
        return out, hub, xdot

    def gravity_parts(self, X):
        """For each state row of X, each body's share of gravity beyond the uniform field at C
        when the gradient is on (kc_sim_gravity_parts): (K, n_total, 6), per body the force at
        its center of mass then the torque about it, B components; zeros without the gradient."""
        cdef double[:, ::1] Xv = np.ascontiguousarray(X, dtype=float)
        if Xv.shape[1] != self.nx:
            raise ValueError(f"X: expected rows of {self.nx} numbers")
        cdef long K = Xv.shape[0], k
        out = np.zeros((K, max(self.n_total, 1), 6))
        cdef double[:, :, ::1] o = out
        for k in range(K):
            kc_sim_gravity_parts(&self.s, &Xv[k, 0], &o[k, 0, 0])
        return out[:, :self.n_total]

    def mass_props(self, omega, theta, theta_dot):
        """(m_sc, r_C/B, inertial velocity of C relative to B), B components."""
        cdef double[::1] w = np.array(omega, dtype=float)
        cdef double[::1] th = _arr(theta, float), thd = _arr(theta_dot, float)
        c_B = np.zeros(3)
        cdot_B = np.zeros(3)
        cdef double[::1] cb = c_B, cd = cdot_B
        cdef double m
        self.s.api.kinematics(self.s.model, self.s.ws, &w[0], &th[0], &thd[0])
        self.s.api.mass_props(self.s.model, self.s.ws, &m, &cb[0], &cd[0])
        return m, c_B, cdot_B

    def time_stage(self, double t, x, long reps):
        """(seconds per kernel call, seconds per full stage) at (t, x), timed in C
        over reps calls each: the loop's own cost per stage is the difference."""
        cdef double[::1] xv = np.array(x, dtype=float)
        out = np.zeros(self.nx)
        cdef double[::1] o = out
        cdef int n = self.n_total
        cdef double z[3]
        cdef double r[3]
        cdef double w[3]
        z[0] = z[1] = z[2] = 0.0
        cdef timespec a, b, c
        cdef long i
        with nogil:
            clock_gettime(CLOCK_MONOTONIC, &a)
            for i in range(reps):
                self.s.api.kinematics(self.s.model, self.s.ws, &xv[9], &xv[12], &xv[12 + n])
                self.s.api.dynamics(self.s.model, self.s.ws, z, z, self.s.u, r, w, &o[12 + n])
            clock_gettime(CLOCK_MONOTONIC, &b)
            for i in range(reps):
                kc_sim_derivative(&self.s, t, &xv[0], &o[0])
            clock_gettime(CLOCK_MONOTONIC, &c)
        kernel = (b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec)
        stage = (c.tv_sec - b.tv_sec) + 1e-9 * (c.tv_nsec - b.tv_nsec)
        return kernel / reps, stage / reps

    @property
    def t(self):
        return self.s.t

    @property
    def steps(self):
        return self.s.step

    @property
    def rejected(self):
        return self.s.rejected

    @property
    def implicit_counts(self):
        """radau5's work so far: Jacobians, factorizations (each a real and a complex
        one), derivative evaluations and Newton iterations."""
        return dict(jacobians=self.s.radau.n_jac, factorizations=self.s.radau.n_lu,
                    derivatives=self.s.radau.n_fev, newton_iterations=self.s.radau.n_newton)

    @property
    def rows(self):
        return self.s.next_row

    @property
    def failed_t(self):
        return self.s.failed_t

    @property
    def failed_what(self):
        """After DRIFT: the WATCH bit of the quantity that moved."""
        return self.s.failed_what

    @property
    def failed_change(self):
        """After DRIFT: its change per step relative to its scale."""
        return self.s.failed_change

    def state(self):
        """A copy of the current state (after a failure: the last one reached)."""
        cdef double[::1] xv = <double[:self.nx]> self.s.x
        return np.array(xv, copy=True)
