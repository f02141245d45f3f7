/* The serialized FMU state's bytes, shared by the native FMUs (ggfmu_blob.h). */
#include "ggfmu_blob.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* ------------------------------------------------------------------ SHA-256 */

/* A compact byte-at-a-time form; a state is a few kB. */
static uint32_t rotr(uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }

static void sha256_block(uint32_t h[8], const unsigned char *p)
{
    static const uint32_t K[64] = {
        0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4,
        0xab1c5ed5, 0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe,
        0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f,
        0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7,
        0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc,
        0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b,
        0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116,
        0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
        0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
        0xc67178f2};
    uint32_t w[64], a[8], t1, t2;
    int i;
    for (i = 0; i < 16; i++)
        w[i] = (uint32_t)p[4 * i] << 24 | (uint32_t)p[4 * i + 1] << 16
               | (uint32_t)p[4 * i + 2] << 8 | (uint32_t)p[4 * i + 3];
    for (i = 16; i < 64; i++)
        w[i] = w[i - 16] + (rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3))
               + w[i - 7] + (rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10));
    memcpy(a, h, sizeof a);
    for (i = 0; i < 64; i++) {
        t1 = a[7] + (rotr(a[4], 6) ^ rotr(a[4], 11) ^ rotr(a[4], 25))
             + ((a[4] & a[5]) ^ (~a[4] & a[6])) + K[i] + w[i];
        t2 = (rotr(a[0], 2) ^ rotr(a[0], 13) ^ rotr(a[0], 22))
             + ((a[0] & a[1]) ^ (a[0] & a[2]) ^ (a[1] & a[2]));
        memmove(a + 1, a, 7 * sizeof a[0]);
        a[4] += t1;
        a[0] = t1 + t2;
    }
    for (i = 0; i < 8; i++)
        h[i] += a[i];
}

void ggfmu_sha256(const unsigned char *data, size_t n, unsigned char digest[GGFMU_DIGEST_SIZE])
{
    uint32_t h[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c,
                     0x1f83d9ab, 0x5be0cd19};
    unsigned char last[128] = {0};
    const size_t full = n / 64, rest = n % 64, tail = rest < 56 ? 64 : 128;
    const unsigned long long bits = (unsigned long long)n * 8u;
    size_t i;
    for (i = 0; i < full; i++)
        sha256_block(h, data + 64 * i);
    if (rest)
        memcpy(last, data + 64 * full, rest);
    last[rest] = 0x80;
    for (i = 0; i < 8; i++)
        last[tail - 1 - i] = (unsigned char)(bits >> (8 * i));
    for (i = 0; i < tail; i += 64)
        sha256_block(h, last + i);
    for (i = 0; i < 32; i++)
        digest[i] = (unsigned char)(h[i / 4] >> (24 - 8 * (i % 4)));
}

/* ------------------------------------------------------------------ writer */

static void put(ggfmu_writer *w, const void *data, size_t n)
{
    if (w->p)
        memcpy(w->p + w->pos, data, n);
    w->pos += n;
}

static void put_u32(ggfmu_writer *w, uint32_t v) { put(w, &v, sizeof v); }

static void put_text16(ggfmu_writer *w, const char *text)
{
    uint16_t n = (uint16_t)strlen(text);
    put(w, &n, sizeof n);
    put(w, text, n);
}

void ggfmu_put_header(ggfmu_writer *w, const char *model, const char *build, uint32_t nfields)
{
    put(w, "GGINSFMU", 8);
    put_u32(w, GGFMU_FORMAT_VERSION);
    put_u32(w, GGFMU_BYTE_ORDER_MARK);
    put_text16(w, model);
    put_text16(w, build);
    put_u32(w, nfields);
}

void ggfmu_put_field(ggfmu_writer *w, int field, uint32_t count, const void *data)
{
    unsigned char name_len = (unsigned char)strlen(w->fields[field].name);
    char type = w->fields[field].type;
    put(w, &name_len, 1);
    put(w, w->fields[field].name, name_len);
    put(w, &type, 1);
    put_u32(w, count);
    put(w, data, type == 's' ? count : 8u * count);
}

void ggfmu_put_digest(ggfmu_writer *w)
{
    unsigned char digest[GGFMU_DIGEST_SIZE] = {0};
    if (w->p)
        ggfmu_sha256(w->p, w->pos, digest);
    put(w, digest, GGFMU_DIGEST_SIZE);
}

/* ------------------------------------------------------------------ reader */

int ggfmu_fail(ggfmu_reader *r, const char *format, const char *arg)
{
    if (!r->why[0])
        snprintf(r->why, sizeof r->why, format, arg);
    return 0;
}

static int take(ggfmu_reader *r, void *dst, size_t n, const char *what)
{
    if (n > r->size - r->pos)
        return ggfmu_fail(r, "truncated in %s", what);
    memcpy(dst, r->p + r->pos, n);
    r->pos += n;
    return 1;
}

static int expect_text16(ggfmu_reader *r, const char *want, const char *what, int is_model)
{
    uint16_t n = 0;
    char got[80], message[200];
    if (!take(r, &n, sizeof n, what))
        return 0;
    if (n > r->size - r->pos)
        return ggfmu_fail(r, "truncated in %s", what);
    if (n != strlen(want) || memcmp(r->p + r->pos, want, n) != 0) {
        size_t shown = n < sizeof got - 1 ? n : sizeof got - 1;
        size_t i;
        for (i = 0; i < shown; i++) {
            unsigned char c = r->p[r->pos + i];
            got[i] = c >= 32 && c < 127 ? (char)c : '?';
        }
        got[shown] = '\0';
        if (is_model)
            snprintf(message, sizeof message, "it is a state of model \"%%s\", not %s", r->model);
        else
            snprintf(message, sizeof message, "it is a state of build \"%%s\" of %s; this FMU "
                     "is build %s", r->model, r->build);
        return ggfmu_fail(r, message, got);
    }
    r->pos += n;
    return 1;
}

/* One field: its name and type must be the schema's; returns its data and count. */
static int read_field(ggfmu_reader *r, int field, uint32_t *count, const unsigned char **data)
{
    const char *name = r->fields[field].name;
    unsigned char name_len = 0;
    char type = 0;
    size_t bytes;
    if (!take(r, &name_len, 1, name))
        return 0;
    if (name_len != strlen(name) || name_len > r->size - r->pos
        || memcmp(r->p + r->pos, name, name_len) != 0)
        return ggfmu_fail(r, "expected the field \"%s\" here", name);
    r->pos += name_len;
    if (!take(r, &type, 1, name) || !take(r, count, sizeof *count, name))
        return 0;
    if (type != r->fields[field].type)
        return ggfmu_fail(r, "the field \"%s\" has the wrong type", name);
    bytes = type == 's' ? *count : 8u * (size_t)*count;
    if ((type != 's' && *count > (r->size - r->pos) / 8u) || bytes > r->size - r->pos)
        return ggfmu_fail(r, "truncated, or the field \"%s\" declares more data than follows",
                          name);
    *data = r->p + r->pos;
    r->pos += bytes;
    return 1;
}

int ggfmu_read(ggfmu_reader *r, uint32_t nfields, uint32_t count[], const unsigned char *data[])
{
    unsigned char digest[GGFMU_DIGEST_SIZE];
    char magic[8], num[16];
    uint32_t u = 0, f;
    /* Integrity first: the digest of everything before it. It catches accidental
     * corruption, not forgery (anyone can recompute it): the model's checks do that. */
    if (r->size < GGFMU_DIGEST_SIZE)
        return ggfmu_fail(r, "%s", "truncated: shorter than its SHA-256 checksum");
    r->size -= GGFMU_DIGEST_SIZE;
    ggfmu_sha256(r->p, r->size, digest);
    if (memcmp(digest, r->p + r->size, GGFMU_DIGEST_SIZE) != 0)
        return ggfmu_fail(r, "%s", "its SHA-256 checksum does not match: corrupted, truncated "
                          "or edited");
    if (!take(r, magic, 8, "the magic") || memcmp(magic, "GGINSFMU", 8) != 0)
        return ggfmu_fail(r, "%s", "not a ggins FMU state (no GGINSFMU magic)");
    if (!take(r, &u, 4, "the version"))
        return 0;
    if (u != GGFMU_FORMAT_VERSION) {
        snprintf(num, sizeof num, "%lu", (unsigned long)u);
        return ggfmu_fail(r, "format version %s; this FMU reads version 2", num);
    }
    if (!take(r, &u, 4, "the byte-order mark"))
        return 0;
    if (u != GGFMU_BYTE_ORDER_MARK)
        return ggfmu_fail(r, "%s", u == 0x04030201u ? "written on a machine of the other byte "
                          "order" : "corrupt byte-order mark");
    if (!expect_text16(r, r->model, "the model", 1) || !expect_text16(r, r->build, "the build", 0))
        return 0;
    if (!take(r, &u, 4, "the field count"))
        return 0;
    if (u != nfields)
        return ggfmu_fail(r, "%s", "the wrong number of fields");
    for (f = 0; f < nfields; f++)
        if (!read_field(r, (int)f, &count[f], &data[f]))
            return 0;
    if (r->pos != r->size)
        return ggfmu_fail(r, "%s", "bytes follow the last field");
    return 1;
}

int ggfmu_get_doubles(ggfmu_reader *r, int field, uint32_t count, const unsigned char *data,
                      double *dst, uint32_t n, int finite)
{
    uint32_t i;
    if (count != n)
        return ggfmu_fail(r, "the field \"%s\" has the wrong number of values",
                          r->fields[field].name);
    if (n)
        memcpy(dst, data, 8u * (size_t)n);
    for (i = 0; finite && i < n; i++)
        if (!isfinite(dst[i]))
            return ggfmu_fail(r, "the field \"%s\" holds a non-finite number",
                              r->fields[field].name);
    return 1;
}
