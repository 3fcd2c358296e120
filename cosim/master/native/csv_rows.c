/*
 * The CSV writer's rows in C, the second file of the C loop's library (cosim/master/native): the
 * recorded rows as CSV lines, the time column from the grid's integers and every other value as
 * CPython's float.__repr__ writes it.  cosim/master/recording.py calls it, with the GIL held,
 * through native.csv_rows().
 */
#include <limits.h>
#include <stdio.h>
#include <string.h>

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
