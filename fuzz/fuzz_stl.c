/* libFuzzer harness: the STL reader (ASCII and binary) must refuse any malformed input with
 * a status code — never crash, hang or read out of bounds — and any mesh it accepts must be
 * usable. Reads from memory through the reader behind ad_mesh_read_stl. Build: make fuzz
 * (clang). */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include <anchordem/anchordem.h>

#include "bed/mesh.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ad_mesh *m = NULL;
    ad_status st = ad_mesh_parse_stl("fuzz.stl", data, size, 1e-3, &m);
    if (st == AD_OK) {
        if (!m || ad_mesh_triangle_count(m) < 1)
            abort(); /* the reader broke its contract */
        double v;
        ad_vec3 c;
        if (ad_mesh_volume(m, &v, &c) == AD_OK && !(isfinite(v) && isfinite(c.x)))
            abort();
    } else if (m) {
        abort();
    }
    ad_mesh_destroy(m);
    return 0;
}
