/*
 * A minimal native FMI 2.0 co-simulation host, as Simulink or Dymola would be: it loads one
 * FMU's shared library with dlopen and drives it through the C API alone.
 *
 *   fmi_host UNZIPDIR MODEL_ID GUID STEPS STEP  [p:VR=VALUE ...] [i:VR=VALUE ...] [o:VR ...] [log:on]
 *
 * p: parameters set in initialization mode, i: inputs set before every step, o: outputs printed
 * (%.17g, one line per communication point, the time first); log:on instantiates with debug
 * logging on (else off, as most hosts run).  Exit code 0 on success; on a bad
 * status the function name and the status are printed to stderr and the exit code is 2.
 */
#include "host_os.h"
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#if defined(__linux__)
#include <dirent.h>
#include <limits.h>
#include <unistd.h>
#endif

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

#define LOAD(name) name##TYPE *name = (name##TYPE *)dlsym(lib, #name); \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 1; }
#define CHECK(call) do { fmi2Status s_ = (call); if (s_ > fmi2Warning) { \
    fprintf(stderr, "%s returned status %d\n", #call, (int)s_); return 2; } } while (0)

/* How many of this process's open files lie in `dir` (Linux: /proc/self/fd; -1 elsewhere): a
 * file the FMU left open keeps a host on Windows from removing the folder it unzipped. */
static int files_open_under(const char *dir)
{
#if defined(__linux__)
    char real_dir[4096], link[300], target[4096];
    if (!realpath(dir, real_dir)) return -1;
    DIR *fds = opendir("/proc/self/fd");
    if (!fds) return -1;
    int n = 0;
    for (struct dirent *e; (e = readdir(fds));) {
        snprintf(link, sizeof link, "/proc/self/fd/%s", e->d_name);
        ssize_t len = readlink(link, target, sizeof target - 1);
        if (len <= 0) continue;
        target[len] = '\0';
        n += strncmp(target, real_dir, strlen(real_dir)) == 0;
    }
    closedir(fds);
    return n;
#else
    (void)dir;
    return -1;
#endif
}

int main(int argc, char **argv)
{
    if (argc < 6) { fprintf(stderr, "usage: %s UNZIPDIR MODEL_ID GUID STEPS STEP [p:VR=V] [i:VR=V] [o:VR]\n", argv[0]); return 1; }
    const char *dir = argv[1], *model = argv[2], *guid = argv[3];
    long steps = atol(argv[4]);
    double h = atof(argv[5]);
    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/" FMU_BINARIES "/%s" FMU_SUFFIX, dir, model);
    resource_uri(resources, sizeof resources, dir);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 1; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2DoStep)
    LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)

    fmi2ValueReference pv[64], iv[64], ov[64];
    fmi2Real pval[64], ival[64], oval[64];
    size_t np = 0, ni = 0, no = 0;
    fmi2Boolean logging_on = fmi2False;
    for (int a = 6; a < argc; ++a) {
        unsigned vr; double v;
        if (sscanf(argv[a], "p:%u=%lf", &vr, &v) == 2 && np < 64) { pv[np] = vr; pval[np++] = v; }
        else if (sscanf(argv[a], "i:%u=%lf", &vr, &v) == 2 && ni < 64) { iv[ni] = vr; ival[ni++] = v; }
        else if (sscanf(argv[a], "o:%u", &vr) == 1 && no < 64) { ov[no++] = vr; }
        else if (strcmp(argv[a], "log:on") == 0) { logging_on = fmi2True; }
        else { fprintf(stderr, "bad argument %s\n", argv[a]); return 1; }
    }
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("native", fmi2CoSimulation, guid, resources, &callbacks, fmi2False, logging_on);
    if (!c) { fprintf(stderr, "fmi2Instantiate returned NULL\n"); return 2; }
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, steps * h));
    CHECK(fmi2EnterInitializationMode(c));
    if (np) CHECK(fmi2SetReal(c, pv, np, pval));
    CHECK(fmi2ExitInitializationMode(c));
    for (long k = 0; k <= steps; ++k) {
        double t = k * h;
        if (ni) CHECK(fmi2SetReal(c, iv, ni, ival));
        CHECK(fmi2GetReal(c, ov, no, oval));
        printf("%.17g", t);
        for (size_t j = 0; j < no; ++j) printf(" %.17g", oval[j]);
        putchar('\n');
        if (k < steps) CHECK(fmi2DoStep(c, t, h, fmi2True));
    }
    CHECK(fmi2Terminate(c));
    fmi2FreeInstance(c);
    fprintf(stderr, "files of the FMU left open: %d\n", files_open_under(dir));
    return 0;
}
