"""CVODE, through the SUNDIALS libraries FMPy ships and its ctypes declarations of them
(fmpy.sundials), set up as FMPy's CVodeSolver sets it up, so that a run equals FMPy's; unlike
FMPy's, a failure in the FMU's calls or a derivative that is not finite ends the integration at
once with the reason, and CVODE's own message names why it cannot proceed."""
from __future__ import annotations

import ctypes
import math
from types import SimpleNamespace

from ..errors import FMUError, UsageError
from . import Solver, number

CV_BDF, CV_NORMAL, CV_SUCCESS, CV_ROOT_RETURN = 2, 1, 0, 2  # cvode.h
FLAGS = {-1: "CV_TOO_MUCH_WORK", -2: "CV_TOO_MUCH_ACC", -3: "CV_ERR_FAILURE", -4: "CV_CONV_FAILURE", -5: "CV_LINIT_FAIL",
         -6: "CV_LSETUP_FAIL", -7: "CV_LSOLVE_FAIL", -8: "CV_RHSFUNC_FAIL", -9: "CV_FIRST_RHSFUNC_ERR", -10: "CV_REPTD_RHSFUNC_ERR",
         -11: "CV_UNREC_RHSFUNC_ERR", -12: "CV_RTFUNC_FAIL", -13: "CV_NLS_INIT_FAIL", -14: "CV_NLS_SETUP_FAIL", -15: "CV_CONSTR_FAIL",
         -16: "CV_NLS_FAIL", -20: "CV_MEM_FAIL", -21: "CV_MEM_NULL", -22: "CV_ILL_INPUT", -25: "CV_BAD_T", -27: "CV_TOO_CLOSE"}
"""cvode.h's names of the failures a run can meet (CVodeGetReturnFlagName would allocate each name)."""


def _sundials() -> SimpleNamespace:
    """fmpy.sundials' modules by name (loading its libraries), or a UsageError where FMPy carries
    none for this machine."""
    try:
        from fmpy.sundials import cvode, cvode_ls, libraries, nvector_serial, sundials_context, sundials_types, sunlinsol_dense, sunmatrix_dense
    except (ImportError, OSError) as exc:
        import fmpy

        raise UsageError(f"solver cvode needs the SUNDIALS libraries FMPy ships, and FMPy {fmpy.__version__} has none for this "
                         f"machine ({fmpy.platform_tuple}: {exc}); choose --solver rk4:step=... or euler:step=...") from None
    return SimpleNamespace(cvode=cvode, cvode_ls=cvode_ls, nvector=nvector_serial, context=sundials_context, types=sundials_types,
                           linsol=sunlinsol_dense, matrix=sunmatrix_dense, libraries=libraries)


class CVode(Solver):
    """CVODE (SUNDIALS 7, as FMPy ships it): variable step and order, BDF with a dense Newton
    solver, relative tolerance ``rtol`` (default 1e-5, FMPy's) and absolute tolerance rtol times
    each state's nominal, steps at most ``max_step`` seconds (default the run's length / 50,
    FMPy's) and at most ``max_steps`` of them between two communication points or events (500);
    state events located by its root finding."""

    name = "cvode"

    def __init__(self, rtol=1e-5, max_step=None, max_steps=500):
        self.rtol = number(self.name, "rtol", rtol)
        self.max_step = None if max_step is None else number(self.name, "max_step", max_step)
        self.max_steps = number(self.name, "max_steps", max_steps, whole=True)
        self.lib = _sundials()
        self.memory = None

    def start(self, model, t: float, horizon: float) -> None:
        super().start(model, t, horizon)
        lib = self.lib
        cvode, cvode_ls, nvector, context, types, linsol, matrix = (lib.cvode, lib.cvode_ls, lib.nvector, lib.context, lib.types,
                                                                    lib.linsol, lib.matrix)
        self.n = max(1, model.nx)  # a model without states integrates a dummy one, x' = 0, as FMPy does
        self.fault: BaseException | None = None
        self.message = ""
        self.context = types.SUNContext()
        self._check(context.SUNContext_Create(types.SUN_COMM_NULL, ctypes.byref(self.context)), "SUNContext_Create", t)
        self.x, self.abstol = nvector.N_VNew_Serial(self.n, self.context), nvector.N_VNew_Serial(self.n, self.context)
        self.px, self.ptol = nvector.NV_DATA_S(self.x), nvector.NV_DATA_S(self.abstol)
        self._tolerances()
        self.memory = cvode.CVodeCreate(CV_BDF, self.context)
        self._callbacks = (cvode.CVRhsFn(self._rhs), cvode.CVRootFn(self._roots), types.SUNErrHandlerFn(self._on_error))
        lib.libraries.sundials_core.SUNContext_ClearErrHandlers(self.context)  # ours alone: CVODE's message in the error, not on stderr
        context.SUNContext_PushErrHandler(self.context, self._callbacks[2], None)
        self._check(cvode.CVodeInit(self.memory, self._callbacks[0], t, self.x), "CVodeInit", t)
        self._check(cvode.CVodeSVtolerances(self.memory, self.rtol, self.abstol), "CVodeSVtolerances", t)
        self._check(cvode.CVodeRootInit(self.memory, model.nz, self._callbacks[1]), "CVodeRootInit", t)
        self.matrix = matrix.SUNDenseMatrix(self.n, self.n, self.context)
        self.linear = linsol.SUNLinSol_Dense(self.x, self.matrix, self.context)
        self._check(cvode_ls.CVodeSetLinearSolver(self.memory, self.linear, self.matrix), "CVodeSetLinearSolver", t)
        self._check(cvode.CVodeSetMaxStep(self.memory, self.max_step if self.max_step is not None else horizon / 50.0),
                    "CVodeSetMaxStep", t)
        self._check(cvode.CVodeSetMaxNumSteps(self.memory, self.max_steps), "CVodeSetMaxNumSteps", t)
        self._check(cvode.CVodeSetNoInactiveRootWarn(self.memory), "CVodeSetNoInactiveRootWarn", t)

    def _tolerances(self) -> None:
        """The states from the FMU into x, and rtol times their nominals into the absolute tolerances."""
        model = self.model
        if model.nx:
            model.states(self.px)
            model.nominals(self.ptol)
            for i in range(self.n):
                self.ptol[i] *= self.rtol
        else:
            self.px[0], self.ptol[0] = 1.0, self.rtol

    def _on_error(self, line, function, file, message, code, user_data, context) -> None:
        self.message = (message or b"").decode("utf-8", "replace")

    def _rhs(self, t, y, ydot, user_data) -> int:
        try:
            model = self.model
            if model.nx:
                model.derivatives(t, self.lib.nvector.NV_DATA_S(y), self.lib.nvector.NV_DATA_S(ydot))
            else:
                model.set_time(t)
                self.lib.nvector.NV_DATA_S(ydot)[0] = 0.0
            return 0
        except BaseException as exc:
            self.fault = exc
            return -1

    def _roots(self, t, y, gout, user_data) -> int:
        try:
            model = self.model
            model.set_time(t)
            if model.nx:
                model.set_states(self.lib.nvector.NV_DATA_S(y))
            model.indicators_into(gout)
            return 0
        except BaseException as exc:
            self.fault = exc
            return -1

    def _check(self, flag: int, function: str, t: float) -> None:
        if self.fault is not None:
            fault, self.fault = self.fault, None
            raise fault
        if flag < 0:
            raise FMUError(self.model.instance, function, t, FLAGS.get(flag, f"flag {flag}"), self.message or "the solver cannot proceed")

    def advance(self, t: float, target: float) -> tuple[float, bool]:
        model, cvode = self.model, self.lib.cvode
        if model.nx:
            model.states(self.px)
        reached = ctypes.c_double(0.0)
        flag = cvode.CVode(self.memory, target, self.x, ctypes.byref(reached), CV_NORMAL)
        self._check(flag, "CVode", reached.value if math.isfinite(reached.value) and reached.value > t else t)
        if model.nx:
            model.set_states(self.px)
        model.set_time(reached.value)
        return reached.value, flag == CV_ROOT_RETURN

    def reset(self, t: float) -> None:
        self._tolerances()
        self._check(self.lib.cvode.CVodeReInit(self.memory, t, self.x), "CVodeReInit", t)

    def close(self) -> None:
        """Free CVODE's memory and vectors (once)."""
        if self.memory is None:
            return
        core = self.lib.libraries.sundials_core
        self.lib.cvode.CVodeFree(ctypes.byref(ctypes.c_void_p(self.memory)))
        self.memory = None
        core.SUNLinSolFree(ctypes.c_void_p(self.linear))  # c_void_p results come back as ints: passed as pointers again
        core.SUNMatDestroy(ctypes.c_void_p(self.matrix))
        self.lib.nvector.N_VDestroy_Serial(self.x)
        self.lib.nvector.N_VDestroy_Serial(self.abstol)
        core.SUNContext_Free(ctypes.byref(self.context))


SOLVER = CVode
