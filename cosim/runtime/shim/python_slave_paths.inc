/*
 * Where a slave's model and its Python come from (included by python_slave.c, before
 * slave_instantiate, which uses them): the model identifier, from this library's own file name;
 * the slave module named in the resources; and the folders the FMU adds to sys.path (its own standard library when it is self-contained,
 * the ones its resources/sys_path.txt lists).
 */

/* The model identifier, of this library's file name; NULL with the reason in *problem. */
static char *own_model_identifier(const char **problem)
{
    char own[4096];
    *problem = "cannot tell the model identifier from this library's file name";
    if (!plat_path_of((const void *)&own_model_identifier, own, sizeof own)) return NULL;
    const char *base = plat_last_separator(own);
    base = base ? base + 1 : own;
    size_t n = strlen(base), suffix = strlen(INNER_SUFFIX);
    if (n <= suffix || strcmp(base + n - suffix, INNER_SUFFIX) != 0) return NULL;
    char *model = malloc(n - suffix + 1);
    if (!model) { *problem = "out of memory"; return NULL; }
    memcpy(model, base, n - suffix);
    model[n - suffix] = '\0';
    return model;
}

static char *first_line(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) return NULL;
    char line[1024];
    char *got = fgets(line, sizeof line, f);
    fclose(f);
    if (!got) return NULL;
    line[strcspn(line, "\r\n")] = '\0';
    return strdup(line);
}

/* The running interpreter's minor version (3.12 -> 12), or -1 with a Python error. */
static long running_minor(void)
{
    PyObject *version = PySys_GetObject("version_info");  /* borrowed */
    PyObject *minor = version ? PySequence_GetItem(version, 1) : NULL;
    long m = minor ? PyLong_AsLong(minor) : -1;
    Py_XDECREF(minor);
    return m;
}

/* `path` at the end of sys.path unless it is there already: 1, or -1 on an error. */
static int append_path(PyObject *sys_path, const char *path)
{
    PyObject *entry = PyUnicode_FromString(path);
    int present = entry ? PySequence_Contains(sys_path, entry) : -1;
    if (present == 0) present = PyList_Append(sys_path, entry) == 0 ? 1 : -1;
    Py_XDECREF(entry);
    return present < 0 ? -1 : 1;
}

/* A self-contained FMU carries the standard-library modules its slave imports.  When the
 * interpreter it runs in is of that version but was started by another FMU (of ours, carrying
 * other modules, or a default one), its own folders go at the end of sys.path: the modules the
 * interpreter has are its own, the ones it lacks come from this FMU.  1, or -1 on an error. */
static int append_own_stdlib(PyObject *sys_path)
{
    char own[4096];
    if (!plat_path_of((const void *)&append_own_stdlib, own, sizeof own)) return 1;
    long m = running_minor();
    if (m < 0) return -1;
    const char *separator = plat_last_separator(own);
    int n = separator ? (int)(separator - own) : 0;
    for (size_t i = 0; i < sizeof BUNDLED_STDLIB / sizeof BUNDLED_STDLIB[0]; ++i) {
        char path[4200], part[128];
        snprintf(part, sizeof part, BUNDLED_STDLIB[i], m);
        snprintf(path, sizeof path, "%.*s/" BUNDLED_HOME "/%s", n, own, part);
        if (plat_exists(path) && append_path(sys_path, path) < 0) return -1;
    }
    return 1;
}

/* The folders the FMU's resources/sys_path.txt lists, appended to sys.path (what the process has
 * comes first, what it lacks from them), those that are there: a line "site-packages" names a
 * folder of the resources (the model's pure-Python requirements, for any CPython); a line
 * "3.11 /a/path" a folder of the building machine's CPython 3.11 (cosim build-fmu
 * --site-packages), for a CPython 3.11 only; in a folder of the resources, "{python}" stands for
 * the running CPython and platform, "cp311-linux-x86_64" (a self-contained FMU's compiled
 * requirements, one folder for each Python it carries).  1, or -1 on an error. */
static int append_listed_paths(PyObject *sys_path, const char *resources)
{
    char list[4200], line[4200], path[8400];
    snprintf(list, sizeof list, "%s/sys_path.txt", resources);
    FILE *f = fopen(list, "r");
    if (!f) return 1;
    long m = running_minor();
    int result = m < 0 ? -1 : 1;
    while (result > 0 && fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = '\0';
        int major = 0, minor = 0, used = 0;
        if (sscanf(line, "%d.%d %n", &major, &minor, &used) == 2) {  /* then `used` is where the path begins */
            if (major != 3 || minor != m) continue;
            snprintf(path, sizeof path, "%s", line + used);
        } else if (line[0] && line[0] != '#') {
            char *python = strstr(line, "{python}");
            if (python) {
                *python = '\0';
                snprintf(path, sizeof path, "%s/%scp3%ld-" PLAT_PYTHON_PLATFORM "%s", resources, line, m, python + strlen("{python}"));
            } else {
                snprintf(path, sizeof path, "%s/%s", resources, line);
            }
        } else {
            continue;
        }
        if (plat_exists(path)) result = append_path(sys_path, path);
    }
    fclose(f);
    return result;
}
