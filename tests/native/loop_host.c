/*
 * A native FMI 2.0 co-simulation host for a closed loop, as OMSimulator, Dymola or Simulink hold
 * one: a plant and a controller FMU (each loaded with dlopen from its own folder) in one process,
 * connected output to input, stepped with a fixed communication step in Gauss-Seidel order:
 * plant outputs -> controller inputs, controller outputs -> plant inputs, then both step.
 *
 *   loop_host PLANT_DIR PLANT_ID PLANT_GUID CTRL_DIR CTRL_ID CTRL_GUID STEPS STEP
 *             FREE LOOPS THREAD TERMINATE [pc:VR=VR ...] [cp:VR=VR ...] [po:VR ...] [co:VR ...]
 *
 * FREE: plant-first | controller-first, the order of fmi2FreeInstance.
 * LOOPS: how many independent closed loops run side by side (each its own two instances of the
 * same two libraries: with 2, two instances of each FMU live in the process at once).
 * THREAD: main | thread | threads: the loops run on the thread that instantiated, or on a new one;
 * with threads each loop has a thread of its own, from its fmi2Instantiate to its fmi2FreeInstance,
 * all at once, and saves, restores and frees the plant's FMU state at every step (as a host that
 * runs several models on several threads, and one that rolls back, does; nothing changes a value).
 * TERMINATE: terminate | no-terminate, whether fmi2Terminate is called before freeing.
 * pc: plant output VR -> controller input VR; cp: controller output -> plant input;
 * po/co: plant/controller outputs printed (%.17g), one line per loop and communication point:
 * "LOOP TIME values...".  The loop's wall time goes to stderr as "loop seconds: S".
 * Exit code 0 on success; on a bad status the function and the status go to stderr, exit code 2.
 */
#include "host_os.h"
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

#define MAXV 32
#define MAXLOOPS 2

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
} Api;

typedef struct { fmi2ValueReference from[MAXV], to[MAXV]; size_t n; } Links;
typedef struct { fmi2ValueReference vr[MAXV]; size_t n; } Outputs;

static Api plant_api, ctrl_api;
static fmi2Component plants[MAXLOOPS], ctrls[MAXLOOPS];
static Links pc, cp;
static Outputs po, co;
static long steps;
static double h;
static int loops;
static volatile int failed = 0;
static int plant_first, terminate, with_states;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s status=%d %s] ", instance, (int)status, category ? category : "");
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

#define CHECK(call) do { fmi2Status s_ = (call); if (s_ > fmi2Warning) { \
    fprintf(stderr, "%s returned status %d\n", #call, (int)s_); failed = 2; return; } } while (0)

static int load(const char *dir, const char *model, Api *api)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/" FMU_BINARIES "/%s" FMU_SUFFIX, dir, model);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 0; }
#define BIND(field, name) if (!(api->field = (name##TYPE *)dlsym(lib, #name))) { fprintf(stderr, "missing %s\n", #name); return 0; }
    BIND(instantiate, fmi2Instantiate) BIND(setup, fmi2SetupExperiment) BIND(enter, fmi2EnterInitializationMode)
    BIND(exit_init, fmi2ExitInitializationMode) BIND(set_real, fmi2SetReal) BIND(get_real, fmi2GetReal)
    BIND(do_step, fmi2DoStep) BIND(terminate, fmi2Terminate) BIND(free_instance, fmi2FreeInstance)
    BIND(get_state, fmi2GetFMUstate) BIND(set_state, fmi2SetFMUstate) BIND(free_state, fmi2FreeFMUstate)
#undef BIND
    return 1;
}

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static fmi2Component start(Api *api, const char *name, const char *dir, const char *guid)
{
    char resources[4096];
    resource_uri(resources, sizeof resources, dir);
    fmi2Component c = api->instantiate(name, fmi2CoSimulation, guid, resources, &callbacks, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "fmi2Instantiate(%s) returned NULL\n", name); return NULL; }
    if (api->setup(c, fmi2False, 0.0, 0.0, fmi2True, steps * h) > fmi2Warning || api->enter(c) > fmi2Warning ||
        api->exit_init(c) > fmi2Warning) {
        fprintf(stderr, "initializing %s failed\n", name);
        return NULL;
    }
    return c;
}

static void transfer(Api *from_api, fmi2Component from, const Links *links, Api *to_api, fmi2Component to)
{
    fmi2Real values[MAXV];
    if (!links->n) return;
    CHECK(from_api->get_real(from, links->from, links->n, values));
    CHECK(to_api->set_real(to, links->to, links->n, values));
}

static void print_outputs(int loop, double t)  /* one line, written whole (another thread may print) */
{
    fmi2Real pv[MAXV], cv[MAXV];
    if (po.n) CHECK(plant_api.get_real(plants[loop], po.vr, po.n, pv));
    if (co.n) CHECK(ctrl_api.get_real(ctrls[loop], co.vr, co.n, cv));
    char line[64 * (2 * MAXV + 2)];
    int used = snprintf(line, sizeof line, "%d %.17g", loop, t);
    for (size_t j = 0; j < po.n; ++j) used += snprintf(line + used, sizeof line - used, " %.17g", pv[j]);
    for (size_t j = 0; j < co.n; ++j) used += snprintf(line + used, sizeof line - used, " %.17g", cv[j]);
    snprintf(line + used, sizeof line - used, "\n");
    fputs(line, stdout);
}

static void roll_back_to_now(int l)  /* the plant's state saved, restored and freed: nothing changes */
{
    fmi2FMUstate state = NULL;
    CHECK(plant_api.get_state(plants[l], &state));
    CHECK(plant_api.set_state(plants[l], state));
    CHECK(plant_api.free_state(plants[l], &state));
}

/* Loops first .. last - 1, stepped together. */
static void run_loops(int first, int last)
{
    for (long k = 0; k <= steps && !failed; ++k) {
        double t = k * h;
        for (int l = first; l < last && !failed; ++l) {
            transfer(&plant_api, plants[l], &pc, &ctrl_api, ctrls[l]);
            transfer(&ctrl_api, ctrls[l], &cp, &plant_api, plants[l]);
            if (!failed) print_outputs(l, t);
            if (with_states && !failed) roll_back_to_now(l);
            if (k < steps && !failed) {
                fmi2Status s = plant_api.do_step(plants[l], t, h, fmi2True);
                if (s > fmi2Warning) { fprintf(stderr, "plant fmi2DoStep returned status %d\n", (int)s); failed = 2; }
                s = ctrl_api.do_step(ctrls[l], t, h, fmi2True);
                if (s > fmi2Warning) { fprintf(stderr, "controller fmi2DoStep returned status %d\n", (int)s); failed = 2; }
            }
        }
    }
}

static void *run(void *unused)
{
    (void)unused;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    run_loops(0, loops);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    fprintf(stderr, "loop seconds: %.9f\n", (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec));
    return NULL;
}

static const char *plant_dir, *plant_id, *plant_guid, *ctrl_dir, *ctrl_id, *ctrl_guid;

static int begin(int l)  /* loop l's two instances, initialized */
{
    char name[32];
    snprintf(name, sizeof name, "plant%d", l);
    if (!(plants[l] = start(&plant_api, name, plant_dir, plant_guid))) return 0;
    snprintf(name, sizeof name, "controller%d", l);
    return (ctrls[l] = start(&ctrl_api, name, ctrl_dir, ctrl_guid)) != NULL;
}

static int end(int l)  /* loop l's two instances terminated (or not) and freed */
{
    if (terminate && (plant_api.terminate(plants[l]) > fmi2Warning || ctrl_api.terminate(ctrls[l]) > fmi2Warning)) {
        fprintf(stderr, "fmi2Terminate failed\n");
        return 0;
    }
    if (plant_first) { plant_api.free_instance(plants[l]); ctrl_api.free_instance(ctrls[l]); }
    else { ctrl_api.free_instance(ctrls[l]); plant_api.free_instance(plants[l]); }
    return 1;
}

static void *whole_loop(void *loop)  /* THREAD = threads: a loop's life on a thread of its own */
{
    int l = (int)(size_t)loop;
    if (!begin(l)) { failed = 2; return NULL; }
    run_loops(l, l + 1);
    if (!failed && !end(l)) failed = 2;
    return NULL;
}

int main(int argc, char **argv)
{
    if (argc < 13) {
        fprintf(stderr, "usage: %s PLANT_DIR PLANT_ID PLANT_GUID CTRL_DIR CTRL_ID CTRL_GUID STEPS STEP FREE LOOPS THREAD TERMINATE "
                        "[pc:VR=VR] [cp:VR=VR] [po:VR] [co:VR]\n", argv[0]);
        return 1;
    }
    plant_dir = argv[1], plant_id = argv[2], plant_guid = argv[3];
    ctrl_dir = argv[4], ctrl_id = argv[5], ctrl_guid = argv[6];
    steps = atol(argv[7]);
    h = atof(argv[8]);
    plant_first = strcmp(argv[9], "plant-first") == 0;
    loops = atoi(argv[10]);
    int in_thread = strcmp(argv[11], "thread") == 0, own_threads = strcmp(argv[11], "threads") == 0;
    with_states = own_threads;
    terminate = strcmp(argv[12], "terminate") == 0;
    if (loops < 1 || loops > MAXLOOPS) { fprintf(stderr, "LOOPS must be 1 or 2\n"); return 1; }
    for (int a = 13; a < argc; ++a) {
        unsigned x, y;
        if (sscanf(argv[a], "pc:%u=%u", &x, &y) == 2 && pc.n < MAXV) { pc.from[pc.n] = x; pc.to[pc.n++] = y; }
        else if (sscanf(argv[a], "cp:%u=%u", &x, &y) == 2 && cp.n < MAXV) { cp.from[cp.n] = x; cp.to[cp.n++] = y; }
        else if (sscanf(argv[a], "po:%u", &x) == 1 && po.n < MAXV) po.vr[po.n++] = x;
        else if (sscanf(argv[a], "co:%u", &x) == 1 && co.n < MAXV) co.vr[co.n++] = x;
        else { fprintf(stderr, "bad argument %s\n", argv[a]); return 1; }
    }
    if (!load(plant_dir, plant_id, &plant_api) || !load(ctrl_dir, ctrl_id, &ctrl_api)) return 1;
    if (own_threads) {
        pthread_t threads[MAXLOOPS];
        for (int l = 0; l < loops; ++l) {
            if (pthread_create(&threads[l], NULL, whole_loop, (void *)(size_t)l) != 0) { fprintf(stderr, "pthread_create failed\n"); return 1; }
        }
        for (int l = 0; l < loops; ++l) pthread_join(threads[l], NULL);
        fflush(stdout);
        return failed;
    }
    for (int l = 0; l < loops; ++l) if (!begin(l)) return 2;
    if (in_thread) {
        pthread_t thread;
        if (pthread_create(&thread, NULL, run, NULL) != 0) { fprintf(stderr, "pthread_create failed\n"); return 1; }
        pthread_join(thread, NULL);
    } else {
        run(NULL);
    }
    if (failed) return failed;
    for (int l = 0; l < loops; ++l) if (!end(l)) return 2;
    fflush(stdout);
    return 0;
}
