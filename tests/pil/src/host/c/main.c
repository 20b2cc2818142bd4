/* The PIL harness of the generated C: the same protocol as the Rust firmware
 * (pil::harness), for the generated double and float observers. It reads pil-input.bin and
 * writes pil-output-c.bin in QEMU's working directory through newlib's semihosting stdio
 * (librdimon); per sample the double state after correct and after predict, then the float
 * (scaled) state after correct and after predict, as raw little-endian values. */
#include <stdio.h>
#include <string.h>
#include "paper_f64.h"
#include "paper_f32.h"

#define HEADER_BYTES (8 + 49 * (8 + 4))
#define RECORD_BYTES (2 * sizeof(double[3][7]) + 2 * sizeof(float[3][7]))

static unsigned char header[HEADER_BYTES];
static unsigned char record[RECORD_BYTES];

int main(void) {
    FILE *in = fopen("pil-input.bin", "rb");
    FILE *out = fopen("pil-output-c.bin", "wb");
    static const double zero64[3][7];
    static const float zero32[3][7];
    paper_f64_t g64;
    paper_f32_t g32;
    double s[6];
    unsigned long samples = 0;
    size_t got;
    if (in == NULL || out == NULL) {
        printf("pil-c: cannot open pil-input.bin or create pil-output-c.bin\n");
        return 1;
    }
    if (fread(header, 1, HEADER_BYTES, in) != HEADER_BYTES || memcmp(header, "GESOPIL1", 8) != 0) {
        printf("pil-c: pil-input.bin has no complete GESOPIL1 header\n");
        return 1;
    }
    paper_f64_init(&g64, zero64);
    paper_f32_init(&g32, zero32);
    while ((got = fread(s, 1, sizeof s, in)) == sizeof s) {
        const double y[3] = {s[0], s[1], s[2]};
        const double u[3] = {s[3], s[4], s[5]};
        const float y32[3] = {(float)s[0], (float)s[1], (float)s[2]};
        const float u32[3] = {(float)s[3], (float)s[4], (float)s[5]};
        unsigned char *at = record;
        paper_f64_correct(&g64, y);
        memcpy(at, g64.x, sizeof g64.x);
        at += sizeof g64.x;
        paper_f64_predict(&g64, u);
        memcpy(at, g64.x, sizeof g64.x);
        at += sizeof g64.x;
        paper_f32_correct(&g32, y32);
        memcpy(at, g32.x, sizeof g32.x);
        at += sizeof g32.x;
        paper_f32_predict(&g32, u32);
        memcpy(at, g32.x, sizeof g32.x);
        if (fwrite(record, 1, RECORD_BYTES, out) != RECORD_BYTES) {
            printf("pil-c: writing pil-output-c.bin failed\n");
            return 1;
        }
        ++samples;
    }
    if (got != 0) {
        printf("pil-c: pil-input.bin ends inside sample %lu\n", samples);
        return 1;
    }
    if (fclose(out) != 0) {
        printf("pil-c: writing pil-output-c.bin failed\n");
        return 1;
    }
    fclose(in);
    printf("pil-c: %lu samples\n", samples);
    return 0;
}
