/*
 * The master's hot loop in C, for a plan whose transfers are all fmi2Real: the same calls in the
 * same order as the Python loop (loops.python_loop: the plan's batched
 * fmi2GetReal/fmi2SetReal, the row, then
 * fmi2DoStep of every component), made through the FMUs' own function pointers, a block of rows
 * at a time.  One call from Python per block instead of six per step.
 *
 * It knows only FMI 2.0's C signatures.  It decides nothing: at the first status above
 * fmi2Warning, a non-finite value read, or a stop request, it returns, and Python names the fault
 * exactly as its own loop does.  Its structs and its enum have ctypes mirrors in __init__.py,
 * field by field (tests/test_native_loop.py reads both and compares them).  Times are t0 + k*h from the integer k, as in Python (compiled with
 * -ffp-contract=off, so no fused multiply-add changes a bit).
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stddef.h>
#include <time.h>

typedef int (*transfer_fn)(void *c, const unsigned int *vr, size_t nvr, double *value);
typedef int (*step_fn)(void *c, double t, double h, int no_set_prior);

typedef struct {
    int is_get;
    transfer_fn f;
    void *c;
    const unsigned int *vr;
    size_t n;
    double *values;     /* the call's own value array */
    const long *slots;  /* get: slots[0] is the first slot written; set: the slot of each value */
} Op;

typedef struct {
    step_fn f;
    void *c;
} Stepper;

typedef struct {            /* shared with Python while the loop runs */
    volatile int stop;      /* set by Master.stop(): end after the row of the current point */
    volatile int running;   /* index of the component in fmi2DoStep, or -1 (with watch) */
    volatile double running_t, running_since;
    volatile long rows_done; /* rows of the current block complete in the buffer */
    int what;               /* why it returned: see the enum */
    int index;              /* the op, the stepper, or the value within the op */
    int status;
    long k;                 /* the communication point where it returned */
} Control;

enum { BLOCK_FULL = 0, DONE = 1, STOPPED = 2, TRANSFER_FAILED = 3, NOT_FINITE = 4, STEP_FAILED = 5 };

typedef struct {            /* one run: what cosim_run_block works on */
    const Op *ops;
    int nops;
    const Stepper *steppers;
    int nsteppers;
    double *slots;          /* the values of the current point, by slot */
    const long *record;     /* the slot of each recorded column */
    int nrecord;
    double *rows;           /* the block's rows: t, then the recorded slots */
    long capacity;          /* rows in a block */
    long k0;                /* the point to start from */
    long n;                 /* the number of steps of the run */
    double t0, h;
    int watch;              /* keep ctl->running up to date */
    int resume;             /* k0's row is recorded already: go on with its steps */
    Control *ctl;
} Loop;

static double monotonic(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Points k0, k0 + 1, ... up to n or until `capacity` rows are in `rows` (each: t, then the
 * recorded slots).  A full block returns right after its last row, before the stop check and the
 * steps of that point (as the Python loop hands a full block to its observers there); the next
 * call continues with `resume` set and k0 that point.  Returns the point to continue from;
 * ctl->what says why it returned. */
long cosim_run_block(const Loop *loop)
{
    const Op *ops = loop->ops;
    const Stepper *steppers = loop->steppers;
    const int nops = loop->nops, nsteppers = loop->nsteppers, nrecord = loop->nrecord, watch = loop->watch;
    double *slots = loop->slots, *rows = loop->rows;
    const long *record = loop->record;
    const long capacity = loop->capacity, n = loop->n;
    const double t0 = loop->t0, h = loop->h;
    Control *ctl = loop->ctl;
    int resume = loop->resume;
    long row = 0;
    ctl->rows_done = 0;
    for (long k = loop->k0; k <= n; ++k) {
        double t = t0 + (double)k * h;
        ctl->k = k;
        if (resume) { resume = 0; goto after_row; }
        for (int i = 0; i < nops; ++i) {
            const Op *op = &ops[i];
            if (op->is_get) {
                int status = op->f(op->c, op->vr, op->n, op->values);
                if (status > 1) { ctl->what = TRANSFER_FAILED; ctl->index = i; ctl->status = status; return k; }
                double *to = slots + op->slots[0];
                for (size_t j = 0; j < op->n; ++j) {
                    double v = op->values[j];
                    if (!isfinite(v)) { ctl->what = NOT_FINITE; ctl->index = i; ctl->status = (int)j; return k; }
                    to[j] = v;
                }
            } else {
                for (size_t j = 0; j < op->n; ++j) op->values[j] = slots[op->slots[j]];
                int status = op->f(op->c, op->vr, op->n, op->values);
                if (status > 1) { ctl->what = TRANSFER_FAILED; ctl->index = i; ctl->status = status; return k; }
            }
        }
        double *out = rows + row * (nrecord + 1);
        out[0] = t;
        for (int j = 0; j < nrecord; ++j) out[j + 1] = slots[record[j]];
        ctl->rows_done = ++row;
        if (row == capacity) { ctl->what = BLOCK_FULL; return k; }
    after_row:
        if (ctl->stop) { ctl->what = STOPPED; return k; }
        if (k < n) {
            for (int j = 0; j < nsteppers; ++j) {
                if (watch) { ctl->running_t = t; ctl->running_since = monotonic(); ctl->running = j; }
                int status = steppers[j].f(steppers[j].c, t, h, 1);
                if (watch) ctl->running = -1;
                if (status > 1) { ctl->what = STEP_FAILED; ctl->index = j; ctl->status = status; return k; }
            }
        }
    }
    ctl->what = DONE;
    return n + 1;
}
