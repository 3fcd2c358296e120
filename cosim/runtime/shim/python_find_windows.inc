/*
 * Where a Windows machine keeps its Python (included by python_host.inc): the python3X.dll the
 * process holds (a Python host's, MATLAB's), the machine's CPython in the order the
 * documentation gives (the registry's PEP 514 entries, the python.org and py launcher install
 * folders, PATH), and its home, the DLL's own folder.  The slave library is linked against
 * python3.dll, the stable ABI's forwarding DLL; the one beside the chosen python3X.dll is loaded
 * first, so that the slave library's imports resolve to the interpreter this library runs.
 */
#include <psapi.h>

#define PYTHON_LIBRARY_NAME "python3%d.dll"
#define PYTHON_LIBRARY_WORDS "python3X.dll"
#define MACHINE_PLACES "the registry (HKEY_CURRENT_USER and HKEY_LOCAL_MACHINE\\Software\\Python\\PythonCore\\3.X\\InstallPath), " \
    "%%LOCALAPPDATA%%\\Programs\\Python\\Python3X, %%ProgramFiles%%\\Python3X, C:\\Python3X, each folder on PATH and the loader's search" /* a format: %% */
#define MISSING_STDLIB "Python 3.%d, but no Lib\\os.py or python3%d.zip beside it"

/* The Python home of a python3X.dll: its folder, when the standard library is there (Lib\os.py,
 * its bytecode alone, or python3X.zip as the embeddable distribution has it); 1 found, 0 none,
 * -1 when the library's own path does not resolve. */
static int home_of(const char *library, int minor, char *home, size_t size)
{
    char folder[4096], landmark[4200];
    if (!plat_real_path(library, folder, sizeof folder)) return -1;
    char *separator = plat_last_separator(folder);
    if (!separator) return 0;
    *separator = '\0';
    snprintf(landmark, sizeof landmark, "%s\\Lib\\os.py", folder);
    int found = plat_is_file(landmark);
    snprintf(landmark, sizeof landmark, "%s\\Lib\\os.pyc", folder);
    found = found || plat_is_file(landmark);
    snprintf(landmark, sizeof landmark, "%s\\python3%d.zip", folder, minor);
    if (!found && !plat_is_file(landmark)) return 0;
    snprintf(home, size, "%s", folder);
    return 1;
}

/* python3.dll beside `library` loaded (kept for the process's life, as the interpreter is). */
static int stable_abi_ready(const char *library, char *problem, size_t size)
{
    char path[4200];
    snprintf(path, sizeof path, "%s", library);
    char *separator = plat_last_separator(path);
    if (!separator) {
        snprintf(problem, size, "cannot locate the folder of the Python this FMU runs in (%s)", library);
        return 0;
    }
    snprintf(separator + 1, sizeof path - (size_t)(separator + 1 - path), "python3.dll");
    if (!plat_load(path, 0)) {
        snprintf(problem, size, "cannot load %s, the stable ABI's DLL of the Python this FMU runs in: %s", path, plat_error());
        return 0;
    }
    return 1;
}

/* The folder a PEP 514 entry names for CPython 3.`minor` (64-bit), or 0. */
static int registered_folder(HKEY root, int minor, char *folder, size_t size)
{
    char key[128];
    DWORD bytes = (DWORD)size;
    snprintf(key, sizeof key, "Software\\Python\\PythonCore\\3.%d\\InstallPath", minor);
    if (RegGetValueA(root, key, NULL, RRF_RT_REG_SZ, NULL, folder, &bytes) != ERROR_SUCCESS) return 0;
    size_t n = strlen(folder);
    while (n > 0 && (folder[n - 1] == '\\' || folder[n - 1] == '/')) folder[--n] = '\0';
    return n > 0;
}

/* The machine's CPython, by the order documented: the build's version first (when the FMU was
 * built on Windows, in the build's own location), then 3.19 down to 3.10, then the older ones,
 * only to name them; each from the registry (the user's installs, then the machine's), the
 * python.org and py launcher folders, each folder on PATH, and last the loader's own search. */
static void *machine_python(int describe, char *home, size_t home_size, char *refused, size_t size)
{
    const char *local = getenv("LOCALAPPDATA"), *programs = getenv("ProgramFiles"), *path_variable = getenv("PATH");
    int minors[NEWEST_MINOR + 1], n = 0;
    if (build.minor >= 0) minors[n++] = build.minor;
    for (int m = NEWEST_MINOR; m >= 6; --m) if (m != build.minor) minors[n++] = m;
    for (int i = 0; i < n; ++i) {
        char dll[64], folder[4096], path[4200];
        snprintf(dll, sizeof dll, "python3%d.dll", minors[i]);
        void *lib = NULL;
        if (minors[i] == build.minor && build.library[0]) lib = candidate(build.library, 1, describe, home, home_size, refused, size);
        static const HKEY roots[] = {HKEY_CURRENT_USER, HKEY_LOCAL_MACHINE};
        for (size_t r = 0; !lib && r < sizeof roots / sizeof roots[0]; ++r) {
            if (!registered_folder(roots[r], minors[i], folder, sizeof folder)) continue;
            snprintf(path, sizeof path, "%.4000s\\%s", folder, dll);
            lib = candidate(path, 0, describe, home, home_size, refused, size);  /* registered but not there: worth a word */
        }
        if (!lib && local) {
            snprintf(path, sizeof path, "%.3000s\\Programs\\Python\\Python3%d\\%s", local, minors[i], dll);
            lib = candidate(path, 1, describe, home, home_size, refused, size);
        }
        if (!lib && programs) {
            snprintf(path, sizeof path, "%.3000s\\Python3%d\\%s", programs, minors[i], dll);
            lib = candidate(path, 1, describe, home, home_size, refused, size);
        }
        if (!lib) {
            snprintf(path, sizeof path, "C:\\Python3%d\\%s", minors[i], dll);
            lib = candidate(path, 1, describe, home, home_size, refused, size);
        }
        if (!lib && path_variable) {
            char copy[8192];
            snprintf(copy, sizeof copy, "%s", path_variable);
            for (char *dir = strtok(copy, ";"); !lib && dir; dir = strtok(NULL, ";")) {
                if (!dir[0]) continue;
                snprintf(path, sizeof path, "%.4000s\\%s", dir, dll);
                lib = candidate(path, 1, describe, home, home_size, refused, size);
            }
        }
        if (!lib) lib = candidate(dll, 1, describe, home, home_size, refused, size);
        if (lib) return lib;
    }
    return NULL;
}

/* "python3XY.dll" (not python3.dll): the interpreter's own DLL. */
static int is_interpreter_dll(const char *path)
{
    const char *base = plat_last_separator(path);
    base = base ? base + 1 : path;
    if (_strnicmp(base, "python3", 7) != 0) return 0;
    const char *digits = base + 7;
    size_t n = strspn(digits, "0123456789");
    return n > 0 && _stricmp(digits + n, ".dll") == 0;
}

/* Bind the python3X.dll the process holds already (a Python host's, MATLAB's): Windows has one
 * namespace of loaded modules, so whoever loaded it, our FMUs run in it.  1 bound, 0 none. */
static int process_python(char *problem, size_t size)
{
    (void)problem, (void)size;
    HMODULE modules[1024];
    DWORD needed = 0;
    if (!EnumProcessModules(GetCurrentProcess(), modules, sizeof modules, &needed)) return 0;
    for (DWORD i = 0; i < needed / sizeof modules[0] && i < sizeof modules / sizeof modules[0]; ++i) {
        char path[4096];
        if (GetModuleFileNameA(modules[i], path, sizeof path) && is_interpreter_dll(path) && bind_python(modules[i])) return 1;
    }
    return 0;
}
