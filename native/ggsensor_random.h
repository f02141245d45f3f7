/* The random numbers of the instrument's noise and spec draws, as numpy makes them:
 * np.random.Generator(np.random.PCG64(SeedSequence(words))).standard_normal(), bit for
 * bit, in portable C99 (no 128-bit integer type, no globals, no allocation).
 *
 * - SeedSequence: M. E. O'Neill's seed_seq_fe hash (pool of four 32-bit words, the
 *   multipliers and shifts below), each entropy word an integer split into 32-bit words
 *   least significant first (0 gives one word 0); generate_state(4, uint64) gives
 *   PCG64's 128-bit seed and stream, most significant word first.
 * - PCG64: the 128-bit LCG with multiplier 0x2360ed051fc65da44385df649fccf645 and the
 *   XSL-RR output (O'Neill 2014, "PCG: A Family of Simple Fast Space-Efficient
 *   Statistically Good Algorithms for Random Number Generation"); step, then output.
 * - a double in [0, 1): the top 53 bits of a 64-bit output times 2^-53;
 * - a standard normal: the 256-layer ziggurat (Marsaglia & Tsang 2000) on 52-bit
 *   integers, with numpy's choice of bits (layer: the low 8, sign: the next one, the
 *   integer: the 52 above) and its tail and wedge tests; tables in ggsensor_ziggurat.h.
 */
#ifndef GGSENSOR_RANDOM_H
#define GGSENSOR_RANDOM_H

#include <stddef.h>
#include <stdint.h>

typedef struct { uint64_t hi, lo; } ggs_u128;
typedef struct { ggs_u128 state, inc; } ggs_pcg64;

/* The most entropy words a seed takes (ggins uses at most five). */
#define GGS_MAX_ENTROPY 8

/* PCG64(SeedSequence([words[0], ..., words[n-1]])); n <= GGS_MAX_ENTROPY. */
void ggs_pcg64_seed(ggs_pcg64 *g, const uint64_t words[], size_t n);
uint64_t ggs_pcg64_next(ggs_pcg64 *g);
double ggs_pcg64_double(ggs_pcg64 *g);
double ggs_standard_normal(ggs_pcg64 *g);
/* n standard normals into out (Generator.standard_normal(n) of a fresh generator). */
void ggs_standard_normals(const uint64_t words[], size_t nwords, double out[], size_t n);

#endif
