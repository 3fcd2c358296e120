/*
 * The master's hot loop in C, for a plan whose transfers are all fmi2Real or fmi3Float64: the same calls in the
 * same order as the Python loop (loops.plan_loop: the plan's batched
 * fmi2GetReal/fmi2SetReal, the row, then
 * fmi2DoStep of every component), made through the FMUs' own function pointers, a block of rows
 * at a time.  One call from Python per block instead of six per step.
 *
 * It knows FMI 2.0's C signatures and FMI 3.0's (fmi3GetFloat64 and fmi3SetFloat64 take the count
 * of values, fmi3DoStep four outputs).  It decides nothing: at the first status above
 * fmi2Warning, a non-finite value read, or a stop request, it returns, and Python names the fault
 * exactly as its own loop does.  Its structs and its enum have ctypes mirrors in __init__.py,
 * field by field (tests/test_native_loop.py reads both and compares them).  Times are t0 + k*h from the integer k, as in Python (compiled with
 * -ffp-contract=off, so no fused multiply-add changes a bit).
 *
 * Another thread (a watchdog's deliver(), Master.stop from a signal handler or a thread) meets
 * the loop only in Control's atomic fields, through the functions at the end: a row is complete
 * in the buffer before rows_done counts it (store-release, read with load-acquire); the step
 * under way is published under a sequence counter, so its index, time and start are read as
 * one; a stop request is a store-release the loop loads with acquire between two points.
 * (csv_rows.c, the CSV writer's formatter, is the other file of this library.)
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <time.h>

enum fmi_status { FMI_OK = 0, FMI_WARNING = 1 };  /* fmi2Status and fmi3Status agree: above FMI_WARNING the loop stops */

typedef int (*transfer_fn)(void *c, const unsigned int *vr, size_t nvr, double *value);
typedef int (*transfer3_fn)(void *c, const unsigned int *vr, size_t nvr, double *value, size_t nvalues);
typedef int (*step_fn)(void *c, double t, double h, int no_set_prior);
typedef int (*step3_fn)(void *c, double t, double h, bool no_set_prior, bool *event, bool *terminate, bool *early, double *last);

typedef struct {
    int is_get;
    transfer_fn f;      /* fmi2GetReal/fmi2SetReal, or (fmi3) fmi3GetFloat64/fmi3SetFloat64 */
    void *c;
    const unsigned int *vr;
    size_t n;
    double *values;     /* the call's own value array */
    const long *slots;  /* get: slots[0] is the first slot written; set: the slot of each value */
    int fmi3;           /* an FMI 3.0 function: it takes the count of values too */
    size_t nvalues;     /* values moved: n, or more where FMI 3.0 arrays are among them */
} Op;

typedef struct {
    step_fn f;          /* fmi2DoStep, or (fmi3) fmi3DoStep */
    void *c;
    int fmi3;
    bool *event, *terminate, *early;  /* fmi3DoStep's outputs: the component's own, read by Python after a refusal */
    double *last;
} Stepper;

typedef struct {            /* shared with Python while the loop runs; the atomic fields with another thread too */
    _Atomic int stop;       /* set by Master.stop() (cosim_stop): end after the row of the current point */
    _Atomic unsigned seq;   /* odd while running, running_t and running_since are being written */
    _Atomic int running;    /* index of the component in fmi2DoStep, or -1 (with watch) */
    _Atomic double running_t, running_since;
    _Atomic long rows_done; /* rows of the current block complete in the buffer (cosim_rows_done) */
    int what;               /* why it returned: see the enum */
    int index;              /* the op, the stepper, or the value within the op */
    int status;
    long k;                 /* the communication point where it returned */
} Control;

enum { BLOCK_FULL = 0, DONE = 1, STOPPED = 2, TRANSFER_FAILED = 3, NOT_FINITE = 4, STEP_FAILED = 5 };
#define RETURNED_EARLY (-1)  /* STEP_FAILED's status when fmi3DoStep returned early, which the master never allows */
#define TERMINATE_ASKED (-2)  /* STEP_FAILED's status when fmi3DoStep succeeded and asked to end the simulation */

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

/* The step under way (j, or -1 for none) published for the watchdog: a seqlock's write. */
static void publish(Control *ctl, int j, double t, double since)
{
    unsigned seq = atomic_load_explicit(&ctl->seq, memory_order_relaxed);
    atomic_store_explicit(&ctl->seq, seq + 1, memory_order_relaxed);
    atomic_thread_fence(memory_order_release);
    atomic_store_explicit(&ctl->running_t, t, memory_order_relaxed);
    atomic_store_explicit(&ctl->running_since, since, memory_order_relaxed);
    atomic_store_explicit(&ctl->running, j, memory_order_relaxed);
    atomic_store_explicit(&ctl->seq, seq + 2, memory_order_release);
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
    atomic_store_explicit(&ctl->rows_done, 0, memory_order_release);
    for (long k = loop->k0; k <= n; ++k) {
        double t = t0 + (double)k * h;
        ctl->k = k;
        if (resume) { resume = 0; goto after_row; }
        for (int i = 0; i < nops; ++i) {
            const Op *op = &ops[i];
            if (op->is_get) {
                int status = op->fmi3 ? ((transfer3_fn)op->f)(op->c, op->vr, op->n, op->values, op->nvalues)
                                      : op->f(op->c, op->vr, op->n, op->values);
                if (status > FMI_WARNING) { ctl->what = TRANSFER_FAILED; ctl->index = i; ctl->status = status; return k; }
                double *to = slots + op->slots[0];
                for (size_t j = 0; j < op->nvalues; ++j) {
                    double v = op->values[j];
                    if (!isfinite(v)) { ctl->what = NOT_FINITE; ctl->index = i; ctl->status = (int)j; return k; }
                    to[j] = v;
                }
            } else {
                for (size_t j = 0; j < op->nvalues; ++j) op->values[j] = slots[op->slots[j]];
                int status = op->fmi3 ? ((transfer3_fn)op->f)(op->c, op->vr, op->n, op->values, op->nvalues)
                                      : op->f(op->c, op->vr, op->n, op->values);
                if (status > FMI_WARNING) { ctl->what = TRANSFER_FAILED; ctl->index = i; ctl->status = status; return k; }
            }
        }
        double *out = rows + row * (nrecord + 1);
        out[0] = t;
        for (int j = 0; j < nrecord; ++j) out[j + 1] = slots[record[j]];
        /* the row invariant: the row is whole before rows_done counts it */
        atomic_store_explicit(&ctl->rows_done, ++row, memory_order_release);
        if (row == capacity) { ctl->what = BLOCK_FULL; return k; }
    after_row:
        if (atomic_load_explicit(&ctl->stop, memory_order_acquire)) { ctl->what = STOPPED; return k; }
        if (k < n) {
            for (int j = 0; j < nsteppers; ++j) {
                if (watch) publish(ctl, j, t, monotonic());
                const Stepper *st = &steppers[j];
                int status = st->fmi3 ? ((step3_fn)st->f)(st->c, t, h, true, st->event, st->terminate, st->early, st->last)
                                      : st->f(st->c, t, h, 1);
                if (watch) publish(ctl, -1, t, 0.0);
                if (status > FMI_WARNING) { ctl->what = STEP_FAILED; ctl->index = j; ctl->status = status; return k; }
                if (st->fmi3 && *st->early) { ctl->what = STEP_FAILED; ctl->index = j; ctl->status = RETURNED_EARLY; return k; }
                if (st->fmi3 && *st->terminate) { ctl->what = STEP_FAILED; ctl->index = j; ctl->status = TERMINATE_ASKED; return k; }
            }
        }
    }
    ctl->what = DONE;
    return n + 1;
}

/* -- for another thread ------------------------------------------------------------------------ */

/* The rows of the current block complete in the buffer: each of them whole. */
long cosim_rows_done(const Control *ctl)
{
    return atomic_load_explicit(&ctl->rows_done, memory_order_acquire);
}

/* The step under way: the index of its component (or -1), its time and its start, read as one
 * (a seqlock's read: again until no write came between). */
int cosim_running(const Control *ctl, double *t, double *since)
{
    for (;;) {
        unsigned before = atomic_load_explicit(&ctl->seq, memory_order_acquire);
        int j = atomic_load_explicit(&ctl->running, memory_order_relaxed);
        double at = atomic_load_explicit(&ctl->running_t, memory_order_relaxed);
        double from = atomic_load_explicit(&ctl->running_since, memory_order_relaxed);
        atomic_thread_fence(memory_order_acquire);
        if (!(before & 1u) && atomic_load_explicit(&ctl->seq, memory_order_relaxed) == before) {
            *t = at;
            *since = from;
            return j;
        }
    }
}

/* Ask the loop to end after the row of the current point. */
void cosim_stop(Control *ctl)
{
    atomic_store_explicit(&ctl->stop, 1, memory_order_release);
}
