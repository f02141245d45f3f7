/* The serialized FMU state's bytes (docs/fmu_state.md, format version 2), shared by
 * every native FMU: the SHA-256 trailer, a writer and a strict reader of the header
 * and the typed fields. A model brings its schema (the field names and types, in
 * order), its model identifier and build id, and checks the values itself. */
#ifndef GGFMU_BLOB_H
#define GGFMU_BLOB_H

#include <stddef.h>
#include <stdint.h>

#define GGFMU_FORMAT_VERSION 2u
#define GGFMU_DIGEST_SIZE 32u            /* SHA-256 */
#define GGFMU_BYTE_ORDER_MARK 0x01020304u

/* One field of a schema: its name and type ('f' float64, 'i' int64, 's' text). */
typedef struct { const char *name; char type; } ggfmu_field;

/* SHA-256 (FIPS 180-4) of n bytes: the blob's integrity check. */
void ggfmu_sha256(const unsigned char *data, size_t n, unsigned char digest[GGFMU_DIGEST_SIZE]);

typedef struct {
    unsigned char *p;                    /* NULL: only count */
    size_t pos;
    const ggfmu_field *fields;
} ggfmu_writer;

/* The magic, version, byte-order mark, model, build and field count. */
void ggfmu_put_header(ggfmu_writer *w, const char *model, const char *build, uint32_t nfields);
/* Field `field` of the schema: name, type, count, then count values (bytes for 's'). */
void ggfmu_put_field(ggfmu_writer *w, int field, uint32_t count, const void *data);
/* The SHA-256 of every byte written before it (zeros while only counting). */
void ggfmu_put_digest(ggfmu_writer *w);

typedef struct {
    const unsigned char *p;
    size_t size, pos;
    const ggfmu_field *fields;
    const char *model, *build;
    char why[512];                       /* the first problem found */
} ggfmu_reader;

/* Record a problem (the first one is kept); returns 0. */
int ggfmu_fail(ggfmu_reader *r, const char *format, const char *arg);
/* The digest first, then the magic, version, byte-order mark, model, build, and that
 * nfields fields follow; then every field's name and type against the schema, its data
 * into data[f] and count[f]; nothing may follow. 1 if all of it holds. */
int ggfmu_read(ggfmu_reader *r, uint32_t nfields, uint32_t count[], const unsigned char *data[]);
/* Copy n doubles of a field that must hold exactly n, all finite if asked. */
int ggfmu_get_doubles(ggfmu_reader *r, int field, uint32_t count, const unsigned char *data,
                      double *dst, uint32_t n, int finite);

#endif
