/* numpy's SeedSequence, PCG64 and ziggurat normal in C (ggsensor_random.h). */
#include "ggsensor_random.h"
#include "ggsensor_ziggurat.h"

#include <math.h>

/* ---------------------------------------------------------------- SeedSequence */
#define POOL 4
#define INIT_A 0x43b0d7e5u
#define MULT_A 0x931e8875u
#define INIT_B 0x8b51f9ddu
#define MULT_B 0x58f38dedu
#define MIX_MULT_L 0xca01f9ddu
#define MIX_MULT_R 0x4973f715u
#define XSHIFT 16

static uint32_t hashmix(uint32_t value, uint32_t *hash_const)
{
    value ^= *hash_const;
    *hash_const *= MULT_A;
    value *= *hash_const;
    return value ^ (value >> XSHIFT);
}

static uint32_t mix(uint32_t x, uint32_t y)
{
    uint32_t result = MIX_MULT_L * x - MIX_MULT_R * y;
    return result ^ (result >> XSHIFT);
}

/* The pool of SeedSequence(entropy) from its 32-bit words. */
static void seed_pool(const uint32_t *entropy, size_t n, uint32_t pool[POOL])
{
    uint32_t hash_const = INIT_A;
    size_t i, j;
    for (i = 0; i < POOL; i++)
        pool[i] = hashmix(i < n ? entropy[i] : 0u, &hash_const);
    for (i = 0; i < POOL; i++)
        for (j = 0; j < POOL; j++)
            if (i != j)
                pool[j] = mix(pool[j], hashmix(pool[i], &hash_const));
    for (i = POOL; i < n; i++)
        for (j = 0; j < POOL; j++)
            pool[j] = mix(pool[j], hashmix(entropy[i], &hash_const));
}

/* generate_state(n64, uint64): 2·n64 32-bit words cycling over the pool, paired low
 * word first. */
static void generate_state(const uint32_t pool[POOL], uint64_t *out, size_t n64)
{
    uint32_t hash_const = INIT_B, w[2];
    size_t i, h;
    for (i = 0; i < n64; i++) {
        for (h = 0; h < 2; h++) {
            uint32_t v = pool[(2 * i + h) % POOL];
            v ^= hash_const;
            hash_const *= MULT_B;
            v *= hash_const;
            w[h] = v ^ (v >> XSHIFT);
        }
        out[i] = (uint64_t)w[0] | (uint64_t)w[1] << 32;
    }
}

/* ---------------------------------------------------------------- 128-bit arithmetic */
static ggs_u128 add128(ggs_u128 a, ggs_u128 b)
{
    ggs_u128 r;
    r.lo = a.lo + b.lo;
    r.hi = a.hi + b.hi + (r.lo < a.lo);
    return r;
}

/* The low 128 bits of a·b. */
static ggs_u128 mul128(ggs_u128 a, ggs_u128 b)
{
    const uint64_t M32 = 0xffffffffu;
    uint64_t a0 = a.lo & M32, a1 = a.lo >> 32, b0 = b.lo & M32, b1 = b.lo >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (p01 & M32) + (p10 & M32);
    ggs_u128 r;
    r.lo = (p00 & M32) | mid << 32;
    r.hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32) + a.hi * b.lo + a.lo * b.hi;
    return r;
}

/* ---------------------------------------------------------------- PCG64 */
static const ggs_u128 PCG_MULT = {0x2360ed051fc65da4u, 0x4385df649fccf645u};

static void pcg_step(ggs_pcg64 *g) { g->state = add128(mul128(g->state, PCG_MULT), g->inc); }

uint64_t ggs_pcg64_next(ggs_pcg64 *g)
{
    unsigned rot;
    uint64_t x;
    pcg_step(g);
    rot = (unsigned)(g->state.hi >> 58);
    x = g->state.hi ^ g->state.lo;
    return (x >> rot) | (x << ((64u - rot) & 63u));
}

void ggs_pcg64_seed(ggs_pcg64 *g, const uint64_t words[], size_t n)
{
    uint32_t entropy[2 * GGS_MAX_ENTROPY], pool[POOL];
    uint64_t s[4];
    size_t i, m = 0;
    for (i = 0; i < n && i < GGS_MAX_ENTROPY; i++) {     /* an integer's 32-bit words */
        uint64_t v = words[i];
        entropy[m++] = (uint32_t)v;
        if (v >> 32)
            entropy[m++] = (uint32_t)(v >> 32);
    }
    seed_pool(entropy, m, pool);
    generate_state(pool, s, 4);
    /* pcg64 srandom: state 0, inc = stream·2 + 1, step, state += seed, step. */
    g->state.hi = g->state.lo = 0;
    g->inc.hi = s[2] << 1 | s[3] >> 63;
    g->inc.lo = s[3] << 1 | 1u;
    pcg_step(g);
    g->state = add128(g->state, (ggs_u128){s[0], s[1]});
    pcg_step(g);
}

double ggs_pcg64_double(ggs_pcg64 *g)
{
    return (double)(ggs_pcg64_next(g) >> 11) * (1.0 / 9007199254740992.0);
}

/* ---------------------------------------------------------------- normal */
double ggs_standard_normal(ggs_pcg64 *g)
{
    for (;;) {
        uint64_t r = ggs_pcg64_next(g);
        int idx = (int)(r & 0xff);
        uint64_t rabs;
        double x;
        r >>= 8;
        rabs = (r >> 1) & UINT64_C(0x000fffffffffffff);
        x = (double)rabs * GGS_ZIGGURAT_WI[idx];
        if (r & 1u)
            x = -x;
        if (rabs < GGS_ZIGGURAT_KI[idx])
            return x;                               /* inside the layer's rectangle */
        if (idx == 0) {                             /* the tail beyond r */
            for (;;) {
                double xx = -GGS_ZIGGURAT_INV_R * log1p(-ggs_pcg64_double(g));
                double yy = -log1p(-ggs_pcg64_double(g));
                if (yy + yy > xx * xx)
                    return ((rabs >> 8) & 1u) ? -(GGS_ZIGGURAT_R + xx) : GGS_ZIGGURAT_R + xx;
            }
        }
        if ((GGS_ZIGGURAT_FI[idx - 1] - GGS_ZIGGURAT_FI[idx]) * ggs_pcg64_double(g)
                + GGS_ZIGGURAT_FI[idx] < exp(-0.5 * x * x))
            return x;                               /* under the density in the wedge */
    }
}

void ggs_standard_normals(const uint64_t words[], size_t nwords, double out[], size_t n)
{
    ggs_pcg64 g;
    size_t i;
    ggs_pcg64_seed(&g, words, nwords);
    for (i = 0; i < n; i++)
        out[i] = ggs_standard_normal(&g);
}
