/*
 * What the test hosts need of their system, for Linux and Windows (the Windows build runs under
 * Wine, cross-compiled by zig): loading an FMU's library, a thread, and the FMU's folder names.
 */
#ifndef HOST_OS_H
#define HOST_OS_H

#include <stdio.h>
#include <string.h>

#if defined(_WIN32)
#define WIN32_LEAN_AND_MEAN
#include <windows.h>

#define FMU_BINARIES "win64"
#define FMU_SUFFIX ".dll"
#define RTLD_NOW 0
#define RTLD_LOCAL 0
static inline void *dlopen(const char *path, int mode)
{
    (void)mode;
    SetErrorMode(SEM_FAILCRITICALERRORS | SEM_NOOPENFILEERRORBOX);  /* a missing DLL is an error code, not a dialog */
    return (void *)LoadLibraryExA(path, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
}
static inline void *dlsym(void *lib, const char *name) { return (void *)GetProcAddress((HMODULE)lib, name); }
static inline int dlclose(void *lib) { return !FreeLibrary((HMODULE)lib); }
static inline const char *dlerror(void)
{
    static char text[64];
    snprintf(text, sizeof text, "Windows error %lu", (unsigned long)GetLastError());
    return text;
}

typedef HANDLE pthread_t;
typedef struct { void *(*run)(void *); void *arg; } host_thread_start;
static DWORD WINAPI host_thread(LPVOID start)
{
    host_thread_start *s = (host_thread_start *)start;
    s->run(s->arg);
    return 0;
}
static inline int pthread_create(pthread_t *thread, void *attributes, void *(*run)(void *), void *arg)
{
    (void)attributes;
    static host_thread_start starts[8];  /* one per thread: several may start at once */
    static int n = 0;
    host_thread_start *start = &starts[n++ % 8];
    start->run = run, start->arg = arg;
    *thread = CreateThread(NULL, 0, host_thread, start, 0, NULL);
    return *thread ? 0 : -1;
}
static inline int pthread_join(pthread_t thread, void **result)
{
    (void)result;
    WaitForSingleObject(thread, INFINITE);
    CloseHandle(thread);
    return 0;
}

/* fmuResourceLocation of a folder: file:///C:/... */
static inline void resource_uri(char *uri, size_t size, const char *dir)
{
    snprintf(uri, size, "file:///%s/resources", dir);
    for (char *p = uri; *p; ++p) if (*p == '\\') *p = '/';
}
#else
#include <dlfcn.h>
#include <pthread.h>

#define FMU_BINARIES "linux64"
#define FMU_SUFFIX ".so"
static inline void resource_uri(char *uri, size_t size, const char *dir) { snprintf(uri, size, "file://%s/resources", dir); }
#endif

#endif
