/* What the fuzz harnesses share (fuzz_fmi2.c, fuzz_fmi3.c): reading the input bytes as
 * numbers, lengths and special values, and the mutation of a serialized FMU state in the
 * byte layout of fmu_src/framework/fmu_state.h (a header, the life-cycle state, flags,
 * five times, the Reals), with or without a repaired length and checksum.
 *
 * Everything here is static inline: each harness is one translation unit and uses what
 * it needs. */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H

#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define MAX_ARRAY 24

typedef struct {
    const uint8_t *p;
    size_t n;
} Input;

static inline uint8_t u8(Input *in) {
    if (in->n == 0) return 0;
    in->n--;
    return *in->p++;
}

static inline uint32_t u32(Input *in) {
    uint32_t v = 0;
    for (int k = 0; k < 4; k++) v |= (uint32_t)u8(in) << (8 * k);
    return v;
}

static inline double raw_double(Input *in) {
    uint64_t v = 0;
    for (int k = 0; k < 8; k++) v |= (uint64_t)u8(in) << (8 * k);
    double x;
    memcpy(&x, &v, sizeof x);
    return x;
}

/* make_corpus.py names these by position */
static const double SPECIAL[] = {
    0.0, -0.0, 1.0, -1.0, 0.5, 0.1, 1e-3, 1e-9, 1e-300, 4.9406564584124654e-324, DBL_MIN, 1e300, DBL_MAX,
    -DBL_MAX, INFINITY, -INFINITY, NAN, -NAN, 3.0, 3.14159265358979, -3.0, 10.0, 100.0, 1e6, -1e6, 1e154,
    2.0, 9.81, 1e-12, 1e-6, 0.01, 1e15,
};
#define N_SPECIAL (sizeof SPECIAL / sizeof SPECIAL[0])

/* mostly special values and small numbers, sometimes any bit pattern */
static inline double real(Input *in) {
    const uint8_t sel = u8(in);
    if (sel < 128) return SPECIAL[sel % N_SPECIAL];
    if (sel < 224) return (double)(int8_t)u8(in) / 16.0;
    return raw_double(in);
}

/* a value reference: mostly one of the model's n (or just past them), sometimes far out */
static inline uint32_t value_reference(Input *in, uint32_t n) {
    const uint8_t sel = u8(in);
    if (sel < 240) return sel % (n + 3);
    return sel < 248 ? UINT32_MAX - (sel - 240) : u32(in);
}

/* an array length: usually small, at most MAX_ARRAY (the harnesses allocate exactly that) */
static inline size_t length(Input *in) {
    const uint8_t sel = u8(in);
    return sel < 192 ? sel % 6 : sel % (MAX_ARRAY + 1);
}

static inline uint32_t crc32(const unsigned char *bytes, size_t n) {
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= bytes[i];
        for (int k = 0; k < 8; k++) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

static inline void put_u32(unsigned char *p, uint32_t v) {
    for (int k = 0; k < 4; k++) p[k] = (unsigned char)(v >> (8 * k));
}

/* The length of the header of a serialized state, up to the interface field (fmu_state.h). */
static inline size_t state_header_length(const char *model_identifier, const char *guid) {
    return 8 + 4 + 4 + 2 + strlen(model_identifier) + 2 + strlen(guid);
}

/* Serialized-state bytes to deserialize: the last serialized ones (when `last` is given and
 * the input agrees) or raw bytes of the input, shortened or lengthened, with up to 7 edits
 * (bytes, doubles, words, or a field of the layout: life-cycle state, flags, a time, a Real
 * value), then maybe with the length field and the checksum repaired. Returns a buffer of
 * *n_out bytes (+1) the caller frees; *null_state is set when the input asks for a NULL
 * FMUState argument. */
static inline unsigned char *mutated_state(Input *in, uint8_t which, const unsigned char *last, size_t n_last,
                                           size_t header, size_t n_real, size_t *n_out, bool *null_state) {
    const bool from_last = last && !(which & 0x40);
    size_t n = from_last ? n_last : length(in) * 8;
    const uint8_t edits = u8(in) % 8, repair = u8(in);
    if (repair & 4) n = n > 0 ? n - 1 - u8(in) % (n < 8 ? n : 8) : 0;
    else if (repair & 8) n += 1 + u8(in) % 8;
    unsigned char *bytes = malloc(n + 1);  /* not calloc: fuzz_fmi3.c makes the FMU's fail */
    if (!bytes) abort();
    memset(bytes, 0, n + 1);
    if (from_last) memcpy(bytes, last, n < n_last ? n : n_last);
    else
        for (size_t k = 0; k < n; k++) bytes[k] = u8(in);
    for (uint8_t e = 0; e < edits && n > 0; e++) {
        size_t at = (size_t)u8(in) * 3 % n;
        const uint8_t how = u8(in);
        if (how >= 200) {
            /* a field: life-cycle state, flags, a time, or a Real value */
            const size_t field = u8(in) % (7 + n_real);
            at = field == 0 ? header + 4 : field == 1 ? header + 8 : header + 12 + 8 * (field - 2);
            if (field >= 7) at += 4;  /* past the count of Reals */
            if (field <= 1 && at + 4 <= n) put_u32(bytes + at, field == 0 ? 1u << (u8(in) % 11) : u8(in) % 4);
            else if (field > 1 && at + 8 <= n) {
                const double x = real(in);
                memcpy(bytes + at, &x, 8);
            }
        } else if (how < 96) {
            bytes[at] = u8(in);
        } else if (how < 160 && at + 8 <= n) {
            const double x = real(in);
            memcpy(bytes + at, &x, 8);
        } else if (at + 4 <= n) {
            put_u32(bytes + at, u32(in));
        }
    }
    if ((repair & 1) && n >= 16) put_u32(bytes + 12, (uint32_t)n);
    if ((repair & 2) && n >= 4) put_u32(bytes + n - 4, crc32(bytes, n - 4));
    *null_state = (repair & 0x80) != 0;
    *n_out = n;
    return bytes;
}

#endif
