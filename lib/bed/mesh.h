/* Internal: the triangle mesh (ad_mesh) and what the shape geometry needs of it. */
#ifndef AD_BED_MESH_H
#define AD_BED_MESH_H

#include <stddef.h>
#include <stdint.h>

#include "anchordem/bed.h"

struct ad_mesh {
    size_t n_vertices, n_triangles;
    double *vertex;     /* n_vertices × 3, m (local frame of the shape) */
    uint32_t *tri;      /* n_triangles × 3 vertex indices, counter-clockwise seen from outside */
    double *normal;     /* n_triangles × 3: unit normal (right-hand rule on the vertex order) */
    double *sphere;     /* n_triangles × 4: bounding sphere centre and radius (early rejection) */
    ad_vec3 lo, hi;     /* bounding box of the vertices */
    double bound_radius; /* largest |vertex|: bounding radius about the local origin */
};

/* Deep copy; NULL on no memory. */
ad_mesh *ad_mesh_copy(const ad_mesh *m);
/* Parses an STL image in memory (ASCII or binary, detected from the content); name is used
 * in messages only. The reader behind ad_mesh_read_stl, exposed for the fuzz harness. */
ad_status ad_mesh_parse_stl(const char *name, const unsigned char *data, size_t size, double scale,
                            ad_mesh **out);
/* The bed's copy of the mesh of shape wall `wall`; NULL if that wall is not a mesh shape
 * (bed_checkpoint.c; a probe read from a checkpoint points its mesh shapes' defs at it). */
const ad_mesh *ad_bed_wall_mesh(const ad_bed *b, int wall);

#endif
