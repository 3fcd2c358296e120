/*
 * What differs between the systems our libraries run on, in one place: loading a library and
 * finding its symbols, the file a loaded object came from, files and paths, a lock, a thread's
 * own variable.  Linux (glibc) and Windows (the Win32 loader, built with zig's MinGW target);
 * everything else in the shim is written once against these.  Where a Python is looked for
 * differs too, and is policy rather than a system call: python_find_posix.inc and
 * python_find_windows.inc.
 */
#ifndef PLATFORM_H
#define PLATFORM_H

#include <stddef.h>
#include <stdio.h>
#include <string.h>

#if defined(_WIN32)
#define WIN32_LEAN_AND_MEAN
#include <windows.h>

#define PLAT_LIBRARY_SUFFIX ".dll"
#define PLAT_PYTHON_PLATFORM "win-amd64"  /* sysconfig.get_platform() of the CPython this library runs in */
#define PLAT_EXPORT __declspec(dllexport)
#define PLAT_THREAD_LOCAL __thread

typedef SRWLOCK plat_mutex;
#define PLAT_MUTEX_INIT SRWLOCK_INIT
static inline void plat_lock(plat_mutex *m) { AcquireSRWLockExclusive(m); }
static inline void plat_unlock(plat_mutex *m) { ReleaseSRWLockExclusive(m); }

/* A library by its path (or, without a folder, by the loader's search), its own folder first for
 * the libraries it needs.  Windows has one namespace of loaded modules: `global` changes nothing. */
static inline void *plat_load(const char *path, int global)
{
    (void)global;
    UINT mode = SetErrorMode(SEM_FAILCRITICALERRORS | SEM_NOOPENFILEERRORBOX);  /* a missing DLL is an error, not a dialog */
    HMODULE lib = LoadLibraryExA(path, NULL, strpbrk(path, "\\/") ? LOAD_WITH_ALTERED_SEARCH_PATH : 0);
    SetErrorMode(mode);
    return (void *)lib;
}

static inline void *plat_symbol(void *lib, const char *name) { return (void *)GetProcAddress((HMODULE)lib, name); }
static inline void plat_unload(void *lib) { FreeLibrary((HMODULE)lib); }

/* The last loading failure, in the system's words. */
static inline const char *plat_error(void)
{
    static char text[512];
    DWORD code = GetLastError();
    if (!FormatMessageA(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, NULL, code, 0, text, sizeof text, NULL))
        snprintf(text, sizeof text, "error %lu", (unsigned long)code);
    text[strcspn(text, "\r\n")] = '\0';
    return text;
}

/* The file of the loaded library that holds `address`. */
static inline int plat_path_of(const void *address, char *path, size_t size)
{
    HMODULE module = NULL;
    if (!GetModuleHandleExA(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT, (LPCSTR)address, &module))
        return 0;
    DWORD n = GetModuleFileNameA(module, path, (DWORD)size);
    return n > 0 && n < size;
}

static inline int plat_is_file(const char *path)
{
    DWORD attributes = GetFileAttributesA(path);
    return attributes != INVALID_FILE_ATTRIBUTES && !(attributes & FILE_ATTRIBUTE_DIRECTORY);
}

static inline int plat_exists(const char *path) { return GetFileAttributesA(path) != INVALID_FILE_ATTRIBUTES; }

static inline int plat_real_path(const char *path, char *out, size_t size)
{
    DWORD n = GetFullPathNameA(path, (DWORD)size, out, NULL);
    return n > 0 && n < size && GetFileAttributesA(out) != INVALID_FILE_ATTRIBUTES;
}

/* A path in the system's code page as Python's wide characters. */
static inline int plat_widen(const char *text, wchar_t *out, size_t size)
{
    return MultiByteToWideChar(CP_ACP, 0, text, -1, out, (int)size) > 0;
}

/* The C library's version where it has one that matters (glibc), else NULL. */
static inline const char *plat_libc_version(void) { return NULL; }

#else
#include <dlfcn.h>
#include <gnu/libc-version.h>
#include <pthread.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <wchar.h>

#define PLAT_LIBRARY_SUFFIX ".so"
#if defined(__aarch64__)
#define PLAT_PYTHON_PLATFORM "linux-aarch64"
#else
#define PLAT_PYTHON_PLATFORM "linux-x86_64"
#endif
#define PLAT_EXPORT __attribute__((visibility("default")))
#define PLAT_THREAD_LOCAL __thread

typedef pthread_mutex_t plat_mutex;
#define PLAT_MUTEX_INIT PTHREAD_MUTEX_INITIALIZER
static inline void plat_lock(plat_mutex *m) { pthread_mutex_lock(m); }
static inline void plat_unlock(plat_mutex *m) { pthread_mutex_unlock(m); }

/* A library by its path (or its soname, by the dynamic linker's search); `global`: its symbols
 * serve the libraries loaded after it (RTLD_GLOBAL), as the slave library needs Python's. */
static inline void *plat_load(const char *path, int global) { return dlopen(path, RTLD_NOW | (global ? RTLD_GLOBAL : RTLD_LOCAL)); }
static inline void *plat_symbol(void *lib, const char *name) { return dlsym(lib, name); }
static inline void plat_unload(void *lib) { dlclose(lib); }

static inline const char *plat_error(void)
{
    const char *text = dlerror();
    return text ? text : "?";
}

static inline int plat_path_of(const void *address, char *path, size_t size)
{
    Dl_info info;
    if (!dladdr(address, &info) || !info.dli_fname) return 0;
    return (size_t)snprintf(path, size, "%s", info.dli_fname) < size;
}

/* A regular file (not /dev/null bound over one, as the tests' imitated machines do). */
static inline int plat_is_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

static inline int plat_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

static inline int plat_widen(const char *text, wchar_t *out, size_t size) { return mbstowcs(out, text, size) != (size_t)-1; }
static inline const char *plat_libc_version(void) { return gnu_get_libc_version(); }

static inline int plat_real_path(const char *path, char *out, size_t size)
{
    char *real = realpath(path, NULL);
    int ok = real && strlen(real) < size;
    if (ok) strcpy(out, real);
    free(real);
    return ok;
}
#endif

/* The last separator of a path ('/' everywhere, '\\' too on Windows), or NULL. */
static inline char *plat_last_separator(const char *path)
{
    char *slash = strrchr(path, '/');
#if defined(_WIN32)
    char *backslash = strrchr(path, '\\');
    if (!slash || (backslash && backslash > slash)) slash = backslash;
#endif
    return slash;
}

#endif
