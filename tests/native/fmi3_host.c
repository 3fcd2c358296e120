/*
 * A minimal native FMI 3.0 co-simulation host, the twin of fmi_host.c: it loads one FMU's
 * library (binaries/<arch>-<system>/) and drives it through the C API alone.
 *
 *   fmi3_host UNZIPDIR MODEL_ID TOKEN STEPS STEP  [p:VR=VALUE ...] [i:VR=VALUE ...] [o:VR ...]
 *
 * The same arguments and output as fmi_host (Float64 values); exit code 0 on success, 2 on a bad
 * status (the function and the status on stderr).
 */
#include "host_os.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#if defined(_WIN32)
#define FMU3_BINARIES "x86_64-windows"
#define SEPARATOR "\\"
#elif defined(__aarch64__)
#define FMU3_BINARIES "aarch64-linux"
#define SEPARATOR "/"
#else
#define FMU3_BINARIES "x86_64-linux"
#define SEPARATOR "/"
#endif

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env;
    fprintf(stderr, "[native status=%d %s] %s\n", (int)status, category ? category : "", message ? message : "");
}

#define LOAD(name) name##TYPE *name = (name##TYPE *)dlsym(lib, #name); \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 1; }
#define CHECK(call) do { fmi3Status s_ = (call); if (s_ > fmi3Warning) { \
    fprintf(stderr, "%s returned status %d\n", #call, (int)s_); return 2; } } while (0)

int main(int argc, char **argv)
{
    if (argc < 6) { fprintf(stderr, "usage: %s UNZIPDIR MODEL_ID TOKEN STEPS STEP [p:VR=V] [i:VR=V] [o:VR]\n", argv[0]); return 1; }
    const char *dir = argv[1], *model = argv[2], *token = argv[3];
    long steps = atol(argv[4]);
    double h = atof(argv[5]);
    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/" FMU3_BINARIES "/%s" FMU_SUFFIX, dir, model);
    snprintf(resources, sizeof resources, "%s" SEPARATOR "resources" SEPARATOR, dir);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 1; }
    LOAD(fmi3InstantiateCoSimulation) LOAD(fmi3EnterInitializationMode) LOAD(fmi3ExitInitializationMode)
    LOAD(fmi3SetFloat64) LOAD(fmi3GetFloat64) LOAD(fmi3DoStep) LOAD(fmi3Terminate) LOAD(fmi3FreeInstance)

    fmi3ValueReference pv[64], iv[64], ov[64];
    fmi3Float64 pval[64], ival[64], oval[64];
    size_t np = 0, ni = 0, no = 0;
    for (int a = 6; a < argc; ++a) {
        unsigned vr; double v;
        if (sscanf(argv[a], "p:%u=%lf", &vr, &v) == 2 && np < 64) { pv[np] = vr; pval[np++] = v; }
        else if (sscanf(argv[a], "i:%u=%lf", &vr, &v) == 2 && ni < 64) { iv[ni] = vr; ival[ni++] = v; }
        else if (sscanf(argv[a], "o:%u", &vr) == 1 && no < 64) { ov[no++] = vr; }
        else { fprintf(stderr, "bad argument %s\n", argv[a]); return 1; }
    }
    fmi3Instance c = fmi3InstantiateCoSimulation("native", token, resources, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0,
                                                 NULL, logger, NULL);
    if (!c) { fprintf(stderr, "fmi3InstantiateCoSimulation returned NULL\n"); return 2; }
    CHECK(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3True, steps * h));
    if (np) CHECK(fmi3SetFloat64(c, pv, np, pval, np));
    CHECK(fmi3ExitInitializationMode(c));
    for (long k = 0; k <= steps; ++k) {
        double t = k * h;
        fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
        fmi3Float64 last = t;
        if (ni) CHECK(fmi3SetFloat64(c, iv, ni, ival, ni));
        CHECK(fmi3GetFloat64(c, ov, no, oval, no));
        printf("%.17g", t);
        for (size_t j = 0; j < no; ++j) printf(" %.17g", oval[j]);
        putchar('\n');
        if (k < steps) CHECK(fmi3DoStep(c, t, h, fmi3True, &event, &terminate, &early, &last));
    }
    CHECK(fmi3Terminate(c));
    fmi3FreeInstance(c);
    return 0;
}
