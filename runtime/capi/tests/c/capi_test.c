/* The C API as a C renderer uses it: open a baked table, select, run hysteresis, check every
 * error status, and answer the queries of a file so that the Rust test can compare each answer
 * with the Rust runtime's.
 *
 * usage: capi_test TABLE QUERIES OUT
 *   QUERIES: records of 4 little-endian floats (light, observer, camera distance, threshold)
 *   OUT:     per query, the LOD (uint32), the probability (float) and outside_grid (uint32)
 *   OUT.switch: for the first 200 queries, the switch distances at its (light, observer,
 *            threshold): lod_count - 1 floats each, then the display and camera conversions:
 *            facetlod_table_observer_distance(pitch = threshold / 1000 m, observer) and
 *            facetlod_camera_distance(world = 1.5 * camera distance, radius 1.5, 1.2 rad, 1440 px)
 */
#include "facetlod.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;
#define CHECK(cond)                                                        \
    do {                                                                   \
        if (!(cond)) {                                                     \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
            failures++;                                                    \
        }                                                                  \
    } while (0)

static unsigned char *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *buf = malloc(n > 0 ? (size_t)n : 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    *len = (size_t)n;
    return buf;
}

static FacetlodTable table; /* static: 8 KiB, 64-byte aligned */
static FacetlodTable scratch;

static void check_errors(const unsigned char *bytes, size_t len) {
    FacetlodSelection s;
    float p;
    CHECK(facetlod_abi_version() == FACETLOD_ABI_VERSION);
    CHECK(facetlod_table_open(NULL, len, &scratch) == FACETLOD_STATUS_NULL_POINTER);
    CHECK(facetlod_table_open(bytes, len, NULL) == FACETLOD_STATUS_NULL_POINTER);
    CHECK(facetlod_table_open(bytes, 10, &scratch) == FACETLOD_STATUS_TRUNCATED);
    CHECK(facetlod_table_open(bytes, len - 1, &scratch) == FACETLOD_STATUS_TRUNCATED);
    unsigned char *copy = malloc(len + 8);
    memcpy(copy, bytes, len);
    memset(copy + len, 0, 8);
    CHECK(facetlod_table_open(copy, len + 8, &scratch) == FACETLOD_STATUS_TRAILING_BYTES);
    copy[len / 2] ^= 0x40;
    CHECK(facetlod_table_open(copy, len, &scratch) == FACETLOD_STATUS_CHECKSUM_MISMATCH);
    copy[len / 2] ^= 0x40;
    copy[0] = 'X';
    CHECK(facetlod_table_open(copy, len, &scratch) == FACETLOD_STATUS_BAD_MAGIC);
    free(copy);
    /* The shared viewing defaults, as the facetlod tools use them. */
    CHECK(FACETLOD_DEFAULT_LIGHT == 100.0 && FACETLOD_DEFAULT_OBSERVER_M == 0.5
          && FACETLOD_DEFAULT_THRESHOLD == 0.25);
    CHECK(facetlod_select(&table, FACETLOD_DEFAULT_LIGHT, FACETLOD_DEFAULT_OBSERVER_M, 4,
                          FACETLOD_DEFAULT_THRESHOLD, &s) == FACETLOD_STATUS_OK);
    CHECK(facetlod_select(NULL, 100, 0.5f, 4, 0.25f, &s) == FACETLOD_STATUS_NULL_POINTER);
    CHECK(facetlod_select(&table, 100, 0.5f, 4, 0.25f, NULL) == FACETLOD_STATUS_NULL_POINTER);
    CHECK(facetlod_probability(&table, 99, 100, 0.5f, 4, &p) == FACETLOD_STATUS_NO_SUCH_LOD);
    CHECK(facetlod_probability(&table, 0, 100, 0.5f, 4, NULL) == FACETLOD_STATUS_NULL_POINTER);
    CHECK(facetlod_lod_count(NULL) == 0);
    CHECK(isnan(facetlod_camera_distance(NULL, 9, 1.5f, 1.2f, 1080)));
    CHECK(isnan(facetlod_camera_distance(&table, 9, -1.5f, 1.2f, 1080)));
    /* A negative world distance is an invalid argument: NaN, as the header says. */
    CHECK(isnan(facetlod_camera_distance(&table, -3, 1.5f, 1.2f, 1080)));
    CHECK(isnan(facetlod_camera_distance(&table, NAN, 1.5f, 1.2f, 1080)));
    CHECK(facetlod_camera_distance(&table, 0, 1.5f, 1.2f, 1080) == 0.0f);
    CHECK(isnan(facetlod_table_observer_distance(&table, 0.0f, 0.6f)));
    CHECK(facetlod_hysteresis_init(NULL) == FACETLOD_STATUS_NULL_POINTER);
    /* NaN: LOD 0, probability 1, outside the grid. */
    CHECK(facetlod_select(&table, NAN, 0.5f, 4, 0.25f, &s) == FACETLOD_STATUS_OK);
    CHECK(s.lod == 0 && s.probability == 1.0f && s.outside_grid == 1);
}

static void check_switch_distances(void) {
    float d[16];
    size_t len = 99;
    unsigned monotone = 7;
    uint32_t n = facetlod_lod_count(&table);
    CHECK(facetlod_switch_distances(&table, 100, 0.5f, 0.25f, d, 16, &len, &monotone) ==
          FACETLOD_STATUS_OK);
    CHECK(len == n - 1 && (monotone == 0 || monotone == 1));
    /* Each finite switch is where the selection reaches that LOD or coarser. */
    for (size_t j = 0; j < len; j++) {
        FacetlodSelection at;
        if (j > 0) CHECK(d[j] >= d[j - 1]);
        if (!isinf(d[j])) {
            CHECK(facetlod_select(&table, 100, 0.5f, d[j], 0.25f, &at) == FACETLOD_STATUS_OK);
            CHECK(at.lod >= j + 1);
        }
    }
    /* Asking for the length, a short array, and null pointers. */
    CHECK(facetlod_switch_distances(&table, 100, 0.5f, 0.25f, NULL, 0, &len, NULL) ==
          (n > 1 ? FACETLOD_STATUS_BUFFER_TOO_SMALL : FACETLOD_STATUS_OK));
    CHECK(len == n - 1);
    CHECK(facetlod_switch_distances(&table, 100, 0.5f, 0.25f, NULL, 4, &len, NULL) ==
          FACETLOD_STATUS_NULL_POINTER);
    /* `out_len` must be writable: null is refused (the header says so). */
    CHECK(facetlod_switch_distances(&table, 100, 0.5f, 0.25f, d, 16, NULL, NULL) ==
          FACETLOD_STATUS_NULL_POINTER);
    CHECK(facetlod_switch_distances(NULL, 100, 0.5f, 0.25f, d, 16, &len, NULL) ==
          FACETLOD_STATUS_NULL_POINTER);
    /* NaN: LOD 0 everywhere. */
    CHECK(facetlod_switch_distances(&table, NAN, 0.5f, 0.25f, d, 16, &len, NULL) ==
          FACETLOD_STATUS_OK);
    CHECK(isinf(d[0]));
    /* Every status has a message. */
    for (uint32_t st = 0; st <= FACETLOD_STATUS_BUFFER_TOO_SMALL; st++) {
        const char *m = facetlod_status_str(st);
        CHECK(m != NULL && strlen(m) > 0 && strcmp(m, "unknown status") != 0);
    }
    CHECK(strcmp(facetlod_status_str(1000), "unknown status") == 0);
    CHECK(strcmp(facetlod_status_str(FACETLOD_STATUS_CHECKSUM_MISMATCH),
                 "table checksum mismatch (a damaged file)") == 0);
}

static void check_hysteresis(void) {
    FacetlodHysteresis h;
    FacetlodSelection plain, hyst;
    CHECK(facetlod_hysteresis_init(&h) == FACETLOD_STATUS_OK);
    /* The first call is a plain selection; walking out and back never picks a LOD over tau. */
    for (int i = 0; i <= 200; i++) {
        float d = 2.0f * powf(64.0f, (float)(i <= 100 ? i : 200 - i) / 100.0f);
        CHECK(facetlod_select_hysteresis(&table, &h, 100, 0.5f, d, 0.3f, 0.05f, &hyst) ==
              FACETLOD_STATUS_OK);
        CHECK(facetlod_select(&table, 100, 0.5f, d, 0.3f, &plain) == FACETLOD_STATUS_OK);
        if (i == 0) CHECK(hyst.lod == plain.lod);
        CHECK(hyst.probability <= 0.3f || hyst.lod == 0);
    }
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: %s TABLE QUERIES OUT\n", argv[0]);
        return 2;
    }
    size_t len = 0, qlen = 0;
    unsigned char *bytes = read_file(argv[1], &len);
    unsigned char *queries = read_file(argv[2], &qlen);
    if (!bytes || !queries) {
        fprintf(stderr, "cannot read the inputs\n");
        return 2;
    }
    FacetlodStatus st = facetlod_table_open(bytes, len, &table);
    if (st != FACETLOD_STATUS_OK) {
        fprintf(stderr, "facetlod_table_open: status %d\n", (int)st);
        return 1;
    }
    CHECK(facetlod_lod_count(&table) >= 2);
    CHECK(facetlod_triangle_count(&table, 0) > facetlod_triangle_count(&table, 1));
    check_errors(bytes, len);
    check_hysteresis();
    check_switch_distances();
    FILE *out = fopen(argv[3], "wb");
    char switch_path[4096];
    snprintf(switch_path, sizeof switch_path, "%s.switch", argv[3]);
    FILE *switch_out = fopen(switch_path, "wb");
    if (!out || !switch_out) return 2;
    size_t n = qlen / 16;
    for (size_t i = 0; i < n; i++) {
        float q[4];
        memcpy(q, queries + 16 * i, 16);
        FacetlodSelection s;
        CHECK(facetlod_select(&table, q[0], q[1], q[2], q[3], &s) == FACETLOD_STATUS_OK);
        fwrite(&s.lod, 4, 1, out);
        fwrite(&s.probability, 4, 1, out);
        fwrite(&s.outside_grid, 4, 1, out);
        if (i < 200) {
            float d[16];
            size_t len = 0;
            CHECK(facetlod_switch_distances(&table, q[0], q[1], q[3], d, 16, &len, NULL) ==
                  FACETLOD_STATUS_OK);
            fwrite(d, 4, len, switch_out);
            float conv[2] = {
                facetlod_table_observer_distance(&table, q[3] / 1000.0f, q[1]),
                facetlod_camera_distance(&table, 1.5f * q[2], 1.5f, 1.2f, 1440.0f),
            };
            fwrite(conv, 4, 2, switch_out);
        }
    }
    fclose(out);
    fclose(switch_out);
    free(bytes);
    free(queries);
    if (failures) {
        fprintf(stderr, "%d checks failed\n", failures);
        return 1;
    }
    printf("capi_test: %zu queries, all checks passed\n", n);
    return 0;
}
