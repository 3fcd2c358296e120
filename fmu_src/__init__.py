"""The mathematics of Liang et al. (2022): the two-link arm, its reference, the APIDSM, ITSM and
ANFTSM control laws, a fixed-step integrator, the paper's metrics and a monolithic closed loop.

Plain Python over floats; nothing here knows about FMI.
"""
