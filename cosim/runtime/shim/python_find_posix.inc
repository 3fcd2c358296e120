/*
 * Where a Linux machine keeps its Python (included by python_host.inc): the libpython of the
 * process, the machine's libpython3.X.so.1.0 in the order the documentation gives, and the
 * Python home above a libpython.
 */
#include <link.h>

#if defined(__aarch64__)
#define MULTIARCH_LIB "/usr/lib/aarch64-linux-gnu"
#else
#define MULTIARCH_LIB "/usr/lib/x86_64-linux-gnu"
#endif
#define PYTHON_LIBRARY_NAME "libpython3.%d"
#define PYTHON_LIBRARY_WORDS "libpython3.X.so.1.0"
#define MACHINE_PLACES "the dynamic linker's path, /usr/local/lib, " MULTIARCH_LIB ", /usr/lib64, /usr/lib and beside each python3 on PATH"
#define MISSING_STDLIB "Python 3.%d, but no lib/python3.%d/os.py above it"

/* The Python home of a libpython: the nearest folder above it holding lib/python3.M/os.py; 1
 * found, 0 none, -1 when the library's own path does not resolve. */
static int home_of(const char *library, int minor, char *home, size_t size)
{
    char real[4096];
    if (!plat_real_path(library, real, sizeof real)) return -1;
    for (int up = 0; up < 4; ++up) {
        char *slash = strrchr(real, '/');
        if (!slash || slash == real) return 0;
        *slash = '\0';
        char landmark[4200];
        snprintf(landmark, sizeof landmark, "%s/lib/python3.%d/os.py", real, minor);
        if (plat_exists(landmark)) {
            snprintf(home, size, "%s", real);
            return 1;
        }
    }
    return 0;
}

/* The slave library resolves the C-API by name against the process's global symbols, which the
 * libpython loaded with RTLD_GLOBAL (or the host's) provides: nothing more to load. */
static int stable_abi_ready(const char *library, char *problem, size_t size)
{
    (void)library, (void)problem, (void)size;
    return 1;
}

/* The prefixes of the python3 programs on PATH (or the default path): <prefix>/bin/python3. */
static void python_prefixes(char prefixes[][4096], int *n, int max)
{
    const char *path = getenv("PATH");
    char copy[8192];
    snprintf(copy, sizeof copy, "%s", path && path[0] ? path : "/usr/local/bin:/usr/bin:/bin");
    for (char *dir = strtok(copy, ":"); dir && *n < max; dir = strtok(NULL, ":")) {
        char program[4200], real[4096];
        snprintf(program, sizeof program, "%s/python3", dir);
        if (!plat_real_path(program, real, sizeof real)) continue;
        for (int up = 0; up < 2; ++up) {
            char *slash = strrchr(real, '/');
            if (slash) *slash = '\0';
        }
        int seen = 0;
        for (int i = 0; i < *n; ++i) seen |= strcmp(prefixes[i], real) == 0;
        if (!seen && real[0]) snprintf(prefixes[(*n)++], 4096, "%s", real);
    }
}

/* The machine's libpython, by the order documented: the build's version first (the one this
 * FMU's bytecode is for, and the one its numbers were checked with), then the newer versions
 * down to 3.10 (a newer CPython is the likelier to be the machine's current one), then the older
 * ones, only to name them when nothing fits; each in the build's own location, the dynamic
 * linker's path (LD_LIBRARY_PATH, its cache, /lib, /usr/lib), the usual folders, and the lib
 * folder of each python3 on PATH. */
static void *machine_python(int describe, char *home, size_t home_size, char *refused, size_t size)
{
    static const char *const folders[] = {"/usr/local/lib", MULTIARCH_LIB, "/usr/lib64", "/usr/lib"};
    char prefixes[8][4096];
    int n_prefixes = 0;
    python_prefixes(prefixes, &n_prefixes, 8);
    int minors[NEWEST_MINOR + 1], n = 0;
    if (build.minor >= 0) minors[n++] = build.minor;
    for (int m = NEWEST_MINOR; m >= 6; --m) if (m != build.minor) minors[n++] = m;
    for (int i = 0; i < n; ++i) {
        char soname[64], path[4200];
        snprintf(soname, sizeof soname, "libpython3.%d.so.1.0", minors[i]);
        void *lib = NULL;
        if (minors[i] == build.minor && build.library[0]) lib = candidate(build.library, 1, describe, home, home_size, refused, size);
        if (!lib) lib = candidate(soname, 1, describe, home, home_size, refused, size);
        for (size_t f = 0; !lib && f < sizeof folders / sizeof folders[0]; ++f) {
            snprintf(path, sizeof path, "%.4000s/%s", folders[f], soname);
            lib = candidate(path, 1, describe, home, home_size, refused, size);
        }
        for (int p = 0; !lib && p < n_prefixes; ++p) {
            snprintf(path, sizeof path, "%.4000s/lib/%s", prefixes[p], soname);
            lib = candidate(path, 1, describe, home, home_size, refused, size);
        }
        if (lib) return lib;
    }
    return NULL;
}

/* A libpython the host loaded privately (RTLD_LOCAL, as MATLAB does), found among the loaded
 * objects.  A second interpreter beside it would take over its symbols for every extension
 * module it imports later (measured: free(): invalid pointer at its next `import array`), and
 * one in a link-map namespace of its own (dlmopen) shares the thread's pthread keys with the
 * host's libc (measured: a crash in PyGILState_Ensure), so our FMUs run in the host's. */
static int find_private(struct dl_phdr_info *info, size_t size, void *data)
{
    (void)size;
    const char *base = info->dlpi_name ? strrchr(info->dlpi_name, '/') : NULL;
    if (base && strncmp(base + 1, "libpython3.", 11) == 0) {
        snprintf((char *)data, 4096, "%s", info->dlpi_name);
        return 1;
    }
    return 0;
}

/* Bind the Python the process holds already: its global one (a Python host, a preloaded
 * libpython), else a private one, made global for the slave library.  1 bound, 0 none, -1 with
 * the reason in `problem`. */
static int process_python(char *problem, size_t size)
{
    char private_lib[4096] = "";
    if (bind_python(RTLD_DEFAULT)) return 1;
    if (!dl_iterate_phdr(find_private, private_lib)) return 0;
    void *lib = dlopen(private_lib, RTLD_NOW | RTLD_NOLOAD);
    if (!lib || !bind_python(lib)) {
        snprintf(problem, size, "the process holds %s privately, and it is not a usable libpython", private_lib);
        return -1;
    }
    if (bound_minor() >= OLDEST_MINOR && !dlopen(private_lib, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL)) {  /* the slave library resolves against it */
        snprintf(problem, size, "cannot make the process's %s visible to this FMU: %s", private_lib, dlerror());
        return -1;
    }
    return 1;
}
