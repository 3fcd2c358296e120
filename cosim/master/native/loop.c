/*
 * The master's hot loop in C, for a plan whose transfers are all fmi2Real or fmi3Float64: the same calls in the
 * same order as the Python loop (loops.python_loop: the plan's batched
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
 */
#define _POSIX_C_SOURCE 200809L
#include <limits.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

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
                int status = op->fmi3 ? ((transfer3_fn)op->f)(op->c, op->vr, op->n, op->values, op->nvalues)
                                      : op->f(op->c, op->vr, op->n, op->values);
                if (status > 1) { ctl->what = TRANSFER_FAILED; ctl->index = i; ctl->status = status; return k; }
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
                const Stepper *st = &steppers[j];
                int status = st->fmi3 ? ((step3_fn)st->f)(st->c, t, h, true, st->event, st->terminate, st->early, st->last)
                                      : st->f(st->c, t, h, 1);
                if (watch) ctl->running = -1;
                if (status > 1) { ctl->what = STEP_FAILED; ctl->index = j; ctl->status = status; return k; }
                if (st->fmi3 && *st->early) { ctl->what = STEP_FAILED; ctl->index = j; ctl->status = RETURNED_EARLY; return k; }
                if (st->fmi3 && *st->terminate) { ctl->what = STEP_FAILED; ctl->index = j; ctl->status = TERMINATE_ASKED; return k; }
            }
        }
    }
    ctl->what = DONE;
    return n + 1;
}

/* -- the CSV writer's rows ------------------------------------------------------------------- */

typedef char *(*repr_fn)(double value, char format, int precision, int flags, int *type);
typedef void (*release_fn)(void *text);
#define ADD_DOT_0 0x02  /* Py_DTSF_ADD_DOT_0: float.__repr__'s "1.0", not "1" */

/* `nrows` rows of `width` doubles as CSV lines into `out` (at most `capacity` bytes): the time
 * column as the grid's decimal, (start + k * step) / 10^places for k = k0, k0 + 1, ... from
 * integers, every other value as float.__repr__ writes it (CPython's own PyOS_double_to_string,
 * `repr`, freed with `release`: called with the GIL held).  Returns the bytes written, -1 when
 * they do not fit, -2 when a row's time is not its grid point t0 + k*h (or the grid's integers
 * would overflow): the caller writes those rows itself. */
long cosim_csv_rows(const double *rows, long nrows, int width, long k0, double t0, double h, long long start, long long step,
                    int places, char *out, long capacity, repr_fn repr, release_fn release)
{
    long long scale = 1;
    for (int i = 0; i < places; ++i) scale *= 10;
    long used = 0;
    for (long r = 0; r < nrows; ++r) {
        const double *row = rows + r * width;
        long k = k0 + r;
        if (row[0] != t0 + (double)k * h) return -2;
        long long limit = LLONG_MAX / 2;  /* |k * step| and |start| below it: their sum cannot overflow */
        if (step != 0 && (long long)k > limit / (step < 0 ? -step : step)) return -2;
        if (start > limit || start < -limit) return -2;
        long long grid = start + (long long)k * step;
        char text[64];
        int n;
        if (places == 0) {
            n = snprintf(text, sizeof text, "%lld", grid);
        } else {
            unsigned long long magnitude = grid < 0 ? (unsigned long long)(-(grid + 1)) + 1 : (unsigned long long)grid;
            unsigned long long whole = magnitude / (unsigned long long)scale, fraction = magnitude % (unsigned long long)scale;
            int digits = places;
            while (digits > 0 && fraction % 10 == 0) { fraction /= 10; --digits; }
            n = digits ? snprintf(text, sizeof text, "%s%llu.%0*llu", grid < 0 ? "-" : "", whole, digits, fraction)
                       : snprintf(text, sizeof text, "%s%llu", grid < 0 ? "-" : "", whole);
        }
        if (used + n + 1 > capacity) return -1;
        memcpy(out + used, text, (size_t)n);
        used += n;
        for (int j = 1; j < width; ++j) {
            char *value = repr(row[j], 'r', 0, ADD_DOT_0, NULL);
            if (!value) return -1;
            size_t length = strlen(value);
            if (used + (long)length + 2 > capacity) { release(value); return -1; }
            out[used++] = ',';
            memcpy(out + used, value, length);
            used += (long)length;
            release(value);
        }
        out[used++] = '\n';
    }
    return used;
}
