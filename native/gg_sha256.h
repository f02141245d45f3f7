/* SHA-256 (FIPS 180-4) of a byte string: the checksum over a whole native FMU state
 * blob (docs/fmu_state.md). */
#ifndef GG_SHA256_H
#define GG_SHA256_H

#include <stddef.h>

#define GG_SHA256_SIZE 32u

void gg_sha256(const unsigned char *data, size_t n, unsigned char digest[GG_SHA256_SIZE]);

#endif
