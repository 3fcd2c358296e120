/*
 * Faults for a host process, preloaded (LD_PRELOAD), for tests/test_faults.py: what a machine out
 * of memory, or a system call that fails where it never fails on a healthy machine, does to our
 * FMUs.  COSIM_FAULT says which (nothing else of the process changes):
 *
 *   alloc:K        the K-th malloc, calloc or realloc called by an FMU's own libraries (a library
 *                  under a binaries/ folder) returns NULL; "cosim-fault: alloc K failed" goes to stderr
 *   dladdr         dladdr finds nothing
 *   dladdr:K       the K-th dladdr called by an FMU's own libraries finds nothing ("cosim-fault: dladdr K failed")
 *   realpath:TEXT  realpath of a path holding TEXT fails (ENOENT)
 *   dlopen-global  dlopen asked to make a loaded library global (RTLD_NOLOAD | RTLD_GLOBAL) fails
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

extern void *__libc_malloc(size_t size);
extern void *__libc_calloc(size_t n, size_t size);
extern void *__libc_realloc(void *p, size_t size);

static int (*real_dladdr)(const void *, Dl_info *);
static void *(*real_dlopen)(const char *, int);
static char *(*real_realpath)(const char *, char *);
static char mode[64], text[4096];
static long fail_at, dladdr_at;
static long allocations, dladdrs;

__attribute__((constructor)) static void start(void)
{
    const char *fault = getenv("COSIM_FAULT");
    real_dladdr = (int (*)(const void *, Dl_info *))dlsym(RTLD_NEXT, "dladdr");
    real_dlopen = (void *(*)(const char *, int))dlsym(RTLD_NEXT, "dlopen");
    real_realpath = (char *(*)(const char *, char *))dlsym(RTLD_NEXT, "realpath");
    if (!fault) return;
    const char *colon = strchr(fault, ':');
    size_t n = colon ? (size_t)(colon - fault) : strlen(fault);
    snprintf(mode, sizeof mode, "%.*s", (int)n, fault);
    if (colon) snprintf(text, sizeof text, "%s", colon + 1);
    if (strcmp(mode, "alloc") == 0) fail_at = atol(text);
    if (strcmp(mode, "dladdr") == 0 && colon) dladdr_at = atol(text);
}

/* Whether `caller` lies in an FMU's own library: one under a binaries/ folder. */
static int in_fmu(const void *caller)
{
    Dl_info info;
    return real_dladdr && real_dladdr(caller, &info) && info.dli_fname && strstr(info.dli_fname, "/binaries/");
}

static void note(const char *what, long k)
{
    char text[128];
    int length = snprintf(text, sizeof text, "cosim-fault: %s %ld failed\n", what, k);
    if (write(2, text, (size_t)length) < 0) return;
}

/* Whether the allocation asked for at `caller` is the one to fail: the K-th of an FMU's. */
static int fails(const void *caller)
{
    if (fail_at <= 0 || !in_fmu(caller) || __atomic_add_fetch(&allocations, 1, __ATOMIC_SEQ_CST) != fail_at) return 0;
    note("alloc", fail_at);
    return 1;
}

void *malloc(size_t size)
{
    if (fails(__builtin_return_address(0))) { errno = ENOMEM; return NULL; }
    return __libc_malloc(size);
}

void *calloc(size_t n, size_t size)
{
    if (fails(__builtin_return_address(0))) { errno = ENOMEM; return NULL; }
    return __libc_calloc(n, size);
}

void *realloc(void *p, size_t size)
{
    if (fails(__builtin_return_address(0))) { errno = ENOMEM; return NULL; }
    return __libc_realloc(p, size);
}

int dladdr(const void *address, Dl_info *info)
{
    if (strcmp(mode, "dladdr") == 0) {
        if (!dladdr_at) return 0;
        if (in_fmu(__builtin_return_address(0)) && __atomic_add_fetch(&dladdrs, 1, __ATOMIC_SEQ_CST) == dladdr_at) {
            note("dladdr", dladdr_at);
            return 0;
        }
    }
    return real_dladdr(address, info);
}

void *dlopen(const char *file, int flags)
{
    if (strcmp(mode, "dlopen-global") == 0 && (flags & RTLD_NOLOAD) && (flags & RTLD_GLOBAL)) return NULL;
    return real_dlopen(file, flags);
}

char *realpath(const char *path, char *resolved)
{
    if (strcmp(mode, "realpath") == 0 && path && strstr(path, text)) { errno = ENOENT; return NULL; }
    return real_realpath(path, resolved);
}
