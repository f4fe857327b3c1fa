/* Triangle meshes: construction, volume and centroid, and the STL reader (ASCII and
 * binary). The reader is strict: anything it does not fully understand is AD_ERR_FORMAT
 * with the file name and the line (ASCII) or facet index (binary). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bed/mesh.h"
#include "common/error.h"
#include "common/vec3.h"

/* Coordinates beyond this would overflow the geometry's products (m). */
#define AD_MESH_MAX_COORD 1e15

static ad_vec3 vtx(const ad_mesh *m, uint32_t k)
{
    return v3(m->vertex[3 * (size_t)k], m->vertex[3 * (size_t)k + 1], m->vertex[3 * (size_t)k + 2]);
}

/* 1 if the triangle a, b, c has zero area to rounding: |e1 × e2| ≤ 1e-12 |e1||e2|. */
static int degenerate(ad_vec3 a, ad_vec3 b, ad_vec3 c)
{
    ad_vec3 e1 = v3_sub(b, a), e2 = v3_sub(c, a);
    double cn = v3_norm(v3_cross(e1, e2));
    return !(cn > 1e-12 * v3_norm(e1) * v3_norm(e2));
}

/* Normals, bounding spheres and box of a mesh whose vertex and tri arrays are filled. */
static ad_status finish(ad_mesh *m)
{
    m->normal = malloc(m->n_triangles * 3 * sizeof(double));
    m->sphere = malloc(m->n_triangles * 4 * sizeof(double));
    if (!m->normal || !m->sphere)
        return ad_fail(NULL, AD_ERR_NOMEM, "mesh: out of memory for %zu triangles", m->n_triangles);
    m->lo = v3(INFINITY, INFINITY, INFINITY);
    m->hi = v3(-INFINITY, -INFINITY, -INFINITY);
    m->bound_radius = 0.0;
    for (size_t k = 0; k < m->n_vertices; k++) {
        ad_vec3 p = vtx(m, (uint32_t)k);
        m->lo = v3(fmin(m->lo.x, p.x), fmin(m->lo.y, p.y), fmin(m->lo.z, p.z));
        m->hi = v3(fmax(m->hi.x, p.x), fmax(m->hi.y, p.y), fmax(m->hi.z, p.z));
        m->bound_radius = fmax(m->bound_radius, v3_norm(p));
    }
    for (size_t t = 0; t < m->n_triangles; t++) {
        ad_vec3 a = vtx(m, m->tri[3 * t]), b = vtx(m, m->tri[3 * t + 1]), c = vtx(m, m->tri[3 * t + 2]);
        ad_vec3 n = v3_unit(v3_cross(v3_sub(b, a), v3_sub(c, a)));
        m->normal[3 * t] = n.x;
        m->normal[3 * t + 1] = n.y;
        m->normal[3 * t + 2] = n.z;
        ad_vec3 o = v3_scale(v3_add(v3_add(a, b), c), 1.0 / 3.0);
        double rad = fmax(v3_norm(v3_sub(a, o)), fmax(v3_norm(v3_sub(b, o)), v3_norm(v3_sub(c, o))));
        m->sphere[4 * t] = o.x;
        m->sphere[4 * t + 1] = o.y;
        m->sphere[4 * t + 2] = o.z;
        m->sphere[4 * t + 3] = rad * (1.0 + 1e-12);
    }
    return AD_OK;
}

void ad_mesh_destroy(ad_mesh *m)
{
    if (!m)
        return;
    free(m->vertex);
    free(m->tri);
    free(m->normal);
    free(m->sphere);
    free(m);
}

ad_status ad_mesh_create(const double *v, size_t nv, const uint32_t *t, size_t nt, ad_mesh **out)
{
    if (!out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_mesh_create: out is NULL");
    *out = NULL;
    if (!v || !t)
        return ad_fail(NULL, AD_ERR_NULL, "ad_mesh_create: vertices or triangles is NULL");
    if (nv < 3 || nv > UINT32_MAX)
        return ad_fail(NULL, AD_ERR_INVALID, "mesh: n_vertices = %zu; must be in 3..%u", nv,
                       (unsigned)UINT32_MAX);
    if (nt < 1 || nt > SIZE_MAX / (12 * sizeof(double)))
        return ad_fail(NULL, AD_ERR_INVALID, "mesh: n_triangles = %zu; must be >= 1", nt);
    for (size_t k = 0; k < 3 * nv; k++)
        if (!isfinite(v[k]) || fabs(v[k]) > AD_MESH_MAX_COORD)
            return ad_fail(NULL, AD_ERR_INVALID,
                           "mesh: vertex %zu coordinate %zu = %g m; must be finite and within ±%g m",
                           k / 3, k % 3, v[k], AD_MESH_MAX_COORD);
    for (size_t k = 0; k < nt; k++) {
        for (int c = 0; c < 3; c++)
            if (t[3 * k + c] >= nv)
                return ad_fail(NULL, AD_ERR_INVALID,
                               "mesh: triangle %zu vertex index %u; must be in 0..%zu", k,
                               (unsigned)t[3 * k + c], nv - 1);
        const uint32_t *q = t + 3 * k;
        ad_vec3 a = v3(v[3 * (size_t)q[0]], v[3 * (size_t)q[0] + 1], v[3 * (size_t)q[0] + 2]);
        ad_vec3 b = v3(v[3 * (size_t)q[1]], v[3 * (size_t)q[1] + 1], v[3 * (size_t)q[1] + 2]);
        ad_vec3 c = v3(v[3 * (size_t)q[2]], v[3 * (size_t)q[2] + 1], v[3 * (size_t)q[2] + 2]);
        if (degenerate(a, b, c))
            return ad_fail(NULL, AD_ERR_INVALID, "mesh: triangle %zu is degenerate (zero area)", k);
    }
    ad_mesh *m = calloc(1, sizeof *m);
    if (!m)
        return ad_fail(NULL, AD_ERR_NOMEM, "ad_mesh_create: out of memory");
    m->n_vertices = nv;
    m->n_triangles = nt;
    m->vertex = malloc(nv * 3 * sizeof(double));
    m->tri = malloc(nt * 3 * sizeof(uint32_t));
    if (!m->vertex || !m->tri) {
        ad_mesh_destroy(m);
        return ad_fail(NULL, AD_ERR_NOMEM, "ad_mesh_create: out of memory");
    }
    memcpy(m->vertex, v, nv * 3 * sizeof(double));
    memcpy(m->tri, t, nt * 3 * sizeof(uint32_t));
    ad_status st = finish(m);
    if (st != AD_OK) {
        ad_mesh_destroy(m);
        return st;
    }
    *out = m;
    return AD_OK;
}

ad_mesh *ad_mesh_copy(const ad_mesh *s)
{
    ad_mesh *m = calloc(1, sizeof *m);
    if (!m)
        return NULL;
    *m = *s;
    m->vertex = malloc(s->n_vertices * 3 * sizeof(double));
    m->tri = malloc(s->n_triangles * 3 * sizeof(uint32_t));
    m->normal = malloc(s->n_triangles * 3 * sizeof(double));
    m->sphere = malloc(s->n_triangles * 4 * sizeof(double));
    if (!m->vertex || !m->tri || !m->normal || !m->sphere) {
        ad_mesh_destroy(m);
        return NULL;
    }
    memcpy(m->vertex, s->vertex, s->n_vertices * 3 * sizeof(double));
    memcpy(m->tri, s->tri, s->n_triangles * 3 * sizeof(uint32_t));
    memcpy(m->normal, s->normal, s->n_triangles * 3 * sizeof(double));
    memcpy(m->sphere, s->sphere, s->n_triangles * 4 * sizeof(double));
    return m;
}

size_t ad_mesh_triangle_count(const ad_mesh *m) { return m ? m->n_triangles : 0; }

ad_status ad_mesh_volume(const ad_mesh *m, double *volume, ad_vec3 *centroid)
{
    if (!m)
        return ad_fail(NULL, AD_ERR_NULL, "ad_mesh_volume: mesh is NULL");
    /* divergence theorem over tetrahedra (o, a, b, c): V = Σ (a−o)·((b−o)×(c−o))/6, centroid
     * = o + Σ V_k (a + b + c − 3o)/4 / V; o = the first vertex, against cancellation */
    const ad_vec3 o = vtx(m, 0);
    double vol = 0.0;
    ad_vec3 mom = v3(0, 0, 0);
    for (size_t t = 0; t < m->n_triangles; t++) {
        ad_vec3 a = v3_sub(vtx(m, m->tri[3 * t]), o), b = v3_sub(vtx(m, m->tri[3 * t + 1]), o),
                c = v3_sub(vtx(m, m->tri[3 * t + 2]), o);
        double dv = v3_dot(a, v3_cross(b, c)) / 6.0;
        vol += dv;
        mom = v3_add(mom, v3_scale(v3_add(v3_add(a, b), c), dv / 4.0));
    }
    if (!(vol > 0))
        return ad_fail(NULL, AD_ERR_STATE,
                       "mesh: volume = %g m^3; a closed, outward-oriented mesh has volume > 0", vol);
    if (volume)
        *volume = vol;
    if (centroid)
        *centroid = v3_add(o, v3_scale(mom, 1.0 / vol));
    return AD_OK;
}

/* ---- STL ---- */

/* A growing soup of facets (9 doubles each) while reading. */
typedef struct soup {
    double *v;
    size_t n, cap;
} soup;

static int soup_push(soup *s, const double f[9])
{
    if (s->n == s->cap) {
        size_t c = s->cap ? 2 * s->cap : 64;
        double *p = realloc(s->v, c * 9 * sizeof(double));
        if (!p)
            return 0;
        s->v = p;
        s->cap = c;
    }
    memcpy(s->v + 9 * s->n, f, 9 * sizeof(double));
    s->n++;
    return 1;
}

/* Checks a facet (scaled coordinates); where names the line or facet for the message. */
static ad_status facet_check(const char *name, const char *where, const double f[9])
{
    for (int k = 0; k < 9; k++)
        if (!isfinite(f[k]) || fabs(f[k]) > AD_MESH_MAX_COORD)
            return ad_fail(NULL, AD_ERR_FORMAT, "%s: %s: coordinate %g m is not finite or beyond ±%g m",
                           name, where, f[k], AD_MESH_MAX_COORD);
    if (degenerate(v3(f[0], f[1], f[2]), v3(f[3], f[4], f[5]), v3(f[6], f[7], f[8])))
        return ad_fail(NULL, AD_ERR_FORMAT, "%s: %s: degenerate facet (zero area)", name, where);
    return AD_OK;
}

/* Builds the mesh from the soup: three vertices per facet (no welding is needed by the
 * contact geometry). */
static ad_status soup_mesh(soup *s, ad_mesh **out)
{
    ad_mesh *m = calloc(1, sizeof *m);
    if (!m)
        return ad_fail(NULL, AD_ERR_NOMEM, "STL: out of memory");
    m->n_vertices = 3 * s->n;
    m->n_triangles = s->n;
    m->vertex = s->v; /* 9 doubles per facet = 3 vertices × 3 */
    s->v = NULL;
    m->tri = malloc(s->n * 3 * sizeof(uint32_t));
    if (!m->tri) {
        ad_mesh_destroy(m);
        return ad_fail(NULL, AD_ERR_NOMEM, "STL: out of memory");
    }
    for (size_t k = 0; k < 3 * s->n; k++)
        m->tri[k] = (uint32_t)k;
    ad_status st = finish(m);
    if (st != AD_OK) {
        ad_mesh_destroy(m);
        return st;
    }
    *out = m;
    return AD_OK;
}

static uint32_t le32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static float lef32(const unsigned char *p)
{
    uint32_t u = le32(p);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

static ad_status parse_binary(const char *name, const unsigned char *d, size_t size, double scale,
                              ad_mesh **out)
{
    const uint32_t n = le32(d + 80);
    if (n == 0)
        return ad_fail(NULL, AD_ERR_FORMAT, "%s: binary STL with 0 facets", name);
    if (n > UINT32_MAX / 3)
        return ad_fail(NULL, AD_ERR_FORMAT, "%s: binary STL: %u facets is too many", name, (unsigned)n);
    soup s = {NULL, 0, 0};
    s.v = malloc((size_t)n * 9 * sizeof(double));
    if (!s.v)
        return ad_fail(NULL, AD_ERR_NOMEM, "%s: out of memory for %u facets", name, (unsigned)n);
    s.cap = n;
    (void)size;
    for (uint32_t k = 0; k < n; k++) {
        const unsigned char *r = d + 84 + 50 * (size_t)k;
        double f[9];
        for (int c = 0; c < 3; c++)
            if (!isfinite(lef32(r + 4 * c))) {
                free(s.v);
                return ad_fail(NULL, AD_ERR_FORMAT, "%s: binary STL facet %u: normal not finite",
                               name, (unsigned)k);
            }
        for (int c = 0; c < 9; c++)
            f[c] = (double)lef32(r + 12 + 4 * c) * scale;
        char where[48];
        snprintf(where, sizeof where, "binary STL facet %u", (unsigned)k);
        ad_status st = facet_check(name, where, f);
        if (st != AD_OK) {
            free(s.v);
            return st;
        }
        soup_push(&s, f); /* within capacity */
    }
    ad_status st = soup_mesh(&s, out);
    free(s.v);
    return st;
}

/* ASCII tokenizer: whitespace-separated tokens with line numbers. */
typedef struct lexer {
    const unsigned char *p, *end;
    long line;
} lexer;

static int is_space(unsigned char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

/* Next token into *t, *len (line in *line); 0 at the end of the data. */
static int next_token(lexer *x, const unsigned char **t, size_t *len, long *line)
{
    while (x->p < x->end && is_space(*x->p)) {
        if (*x->p == '\n')
            x->line++;
        x->p++;
    }
    if (x->p >= x->end)
        return 0;
    *t = x->p;
    *line = x->line;
    while (x->p < x->end && !is_space(*x->p))
        x->p++;
    *len = (size_t)(x->p - *t);
    return 1;
}

/* Skips to the end of the current line (solid names). */
static void skip_line(lexer *x)
{
    while (x->p < x->end && *x->p != '\n')
        x->p++;
}

static int keyword_is(const unsigned char *t, size_t len, const char *kw)
{
    size_t n = strlen(kw);
    if (len != n)
        return 0;
    for (size_t k = 0; k < n; k++) {
        unsigned char c = t[k];
        if (c >= 'A' && c <= 'Z')
            c = (unsigned char)(c - 'A' + 'a');
        if (c != (unsigned char)kw[k])
            return 0;
    }
    return 1;
}

/* Printable copy of a token for messages (at most 24 characters). */
static const char *shown(const unsigned char *t, size_t len, char buf[32])
{
    size_t n = len < 24 ? len : 24, k;
    for (k = 0; k < n; k++)
        buf[k] = (t[k] >= 32 && t[k] < 127) ? (char)t[k] : '?';
    if (len > n && k + 3 < 32) {
        buf[k++] = '.';
        buf[k++] = '.';
        buf[k++] = '.';
    }
    buf[k] = '\0';
    return buf;
}

static ad_status expect_kw(const char *name, lexer *x, const char *kw)
{
    const unsigned char *t;
    size_t len;
    long line;
    char buf[32];
    if (!next_token(x, &t, &len, &line))
        return ad_fail(NULL, AD_ERR_FORMAT, "%s: line %ld: truncated: expected '%s' at the end of the file",
                       name, x->line, kw);
    if (!keyword_is(t, len, kw))
        return ad_fail(NULL, AD_ERR_FORMAT, "%s: line %ld: expected '%s', found '%s'", name, line, kw,
                       shown(t, len, buf));
    return AD_OK;
}

static ad_status expect_number(const char *name, lexer *x, double *v)
{
    const unsigned char *t;
    size_t len;
    long line;
    char buf[32], num[64];
    if (!next_token(x, &t, &len, &line))
        return ad_fail(NULL, AD_ERR_FORMAT, "%s: line %ld: truncated: expected a number at the end of the file",
                       name, x->line);
    if (len >= sizeof num)
        return ad_fail(NULL, AD_ERR_FORMAT, "%s: line %ld: malformed number '%s'", name, line,
                       shown(t, len, buf));
    memcpy(num, t, len);
    num[len] = '\0';
    char *end = NULL;
    double d = strtod(num, &end);
    if (end != num + len)
        return ad_fail(NULL, AD_ERR_FORMAT, "%s: line %ld: malformed number '%s'", name, line,
                       shown(t, len, buf));
    if (!isfinite(d))
        return ad_fail(NULL, AD_ERR_FORMAT, "%s: line %ld: number '%s' is not finite", name, line,
                       shown(t, len, buf));
    *v = d;
    return AD_OK;
}

static ad_status parse_facets(const char *name, lexer *x, double scale, soup *s)
{
    const unsigned char *t;
    size_t len;
    long line;
    char buf[32];
    for (;;) {
        if (!next_token(x, &t, &len, &line))
            return ad_fail(NULL, AD_ERR_FORMAT, "%s: line %ld: truncated: no 'endsolid'", name, x->line);
        if (keyword_is(t, len, "endsolid")) {
            skip_line(x); /* optional name */
            if (!next_token(x, &t, &len, &line))
                return AD_OK;
            if (!keyword_is(t, len, "solid"))
                return ad_fail(NULL, AD_ERR_FORMAT, "%s: line %ld: expected 'solid' or the end after 'endsolid', found '%s'",
                               name, line, shown(t, len, buf));
            skip_line(x);
            continue;
        }
        if (!keyword_is(t, len, "facet"))
            return ad_fail(NULL, AD_ERR_FORMAT, "%s: line %ld: expected 'facet' or 'endsolid', found '%s'",
                           name, line, shown(t, len, buf));
        const long facet_line = line;
        double nrm[3], f[9];
        AD_TRY(expect_kw(name, x, "normal"));
        for (int k = 0; k < 3; k++)
            AD_TRY(expect_number(name, x, &nrm[k]));
        AD_TRY(expect_kw(name, x, "outer"));
        AD_TRY(expect_kw(name, x, "loop"));
        for (int v = 0; v < 3; v++) {
            AD_TRY(expect_kw(name, x, "vertex"));
            for (int k = 0; k < 3; k++) {
                AD_TRY(expect_number(name, x, &f[3 * v + k]));
                f[3 * v + k] *= scale;
            }
        }
        AD_TRY(expect_kw(name, x, "endloop"));
        AD_TRY(expect_kw(name, x, "endfacet"));
        char where[64];
        snprintf(where, sizeof where, "line %ld (facet %zu)", facet_line, s->n);
        AD_TRY(facet_check(name, where, f));
        if (!soup_push(s, f))
            return ad_fail(NULL, AD_ERR_NOMEM, "%s: out of memory at facet %zu", name, s->n);
    }
}

static ad_status parse_ascii(const char *name, const unsigned char *d, size_t size, double scale,
                             ad_mesh **out)
{
    lexer x = {d, d + size, 1};
    AD_TRY(expect_kw(name, &x, "solid"));
    skip_line(&x);
    soup s = {NULL, 0, 0};
    ad_status st = parse_facets(name, &x, scale, &s);
    if (st == AD_OK && s.n == 0)
        st = ad_fail(NULL, AD_ERR_FORMAT, "%s: line %ld: ASCII STL without facets", name, x.line);
    if (st == AD_OK && s.n > UINT32_MAX / 3)
        st = ad_fail(NULL, AD_ERR_FORMAT, "%s: %zu facets is too many", name, s.n);
    if (st == AD_OK)
        st = soup_mesh(&s, out);
    free(s.v);
    return st;
}

/* Starts with "solid" (after white space) followed by white space or the end. */
static int looks_ascii(const unsigned char *d, size_t size)
{
    size_t k = 0;
    while (k < size && is_space(d[k]))
        k++;
    return size - k >= 5 && keyword_is(d + k, 5, "solid") && (size - k == 5 || is_space(d[k + 5]));
}

ad_status ad_mesh_parse_stl(const char *name, const unsigned char *d, size_t size, double scale,
                            ad_mesh **out)
{
    if (!out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_mesh_read_stl: out is NULL");
    *out = NULL;
    if (!name)
        name = "STL";
    if (!d && size > 0)
        return ad_fail(NULL, AD_ERR_NULL, "%s: data is NULL", name);
    if (!(scale > 0) || !isfinite(scale))
        return ad_fail(NULL, AD_ERR_INVALID, "%s: scale = %g; must be > 0 and finite", name, scale);
    /* binary exactly when the size is 84 + 50 n for the declared count n: a binary header
     * may itself begin with "solid" */
    if (size >= 84 && (uint64_t)size == 84 + 50 * (uint64_t)le32(d + 80))
        return parse_binary(name, d, size, scale, out);
    if (looks_ascii(d, size)) {
        ad_status st = parse_ascii(name, d, size, scale, out);
        if (st == AD_ERR_FORMAT && size >= 84) {
            /* keep the ASCII message, add what the binary reading would have needed */
            char msg[AD_ERRMSG_LEN];
            snprintf(msg, sizeof msg, "%s", ad_last_error());
            return ad_fail(NULL, AD_ERR_FORMAT, "%s (nor binary: %u facets need %llu bytes, file has %zu)",
                           msg, (unsigned)le32(d + 80),
                           (unsigned long long)(84 + 50 * (uint64_t)le32(d + 80)), size);
        }
        return st;
    }
    if (size < 84)
        return ad_fail(NULL, AD_ERR_FORMAT,
                       "%s: truncated: %zu bytes, shorter than a binary STL header (84) and not ASCII ('solid')",
                       name, size);
    return ad_fail(NULL, AD_ERR_FORMAT,
                   "%s: binary STL: header declares %u facets, which need 84 + 50 x %u = %llu bytes, "
                   "but the file has %zu (truncated or wrong count)",
                   name, (unsigned)le32(d + 80), (unsigned)le32(d + 80),
                   (unsigned long long)(84 + 50 * (uint64_t)le32(d + 80)), size);
}

ad_status ad_mesh_read_stl(const char *path, double scale, ad_mesh **out)
{
    if (!out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_mesh_read_stl: out is NULL");
    *out = NULL;
    if (!path)
        return ad_fail(NULL, AD_ERR_NULL, "ad_mesh_read_stl: path is NULL");
    if (!(scale > 0) || !isfinite(scale))
        return ad_fail(NULL, AD_ERR_INVALID, "%s: scale = %g; must be > 0 and finite", path, scale);
    FILE *f = fopen(path, "rb");
    if (!f)
        return ad_fail(NULL, AD_ERR_IO, "%s: cannot open for reading", path);
    unsigned char *buf = NULL;
    size_t n = 0, cap = 0;
    for (;;) {
        if (n == cap) {
            size_t c = cap ? 2 * cap : 65536;
            unsigned char *p = realloc(buf, c);
            if (!p) {
                free(buf);
                fclose(f);
                return ad_fail(NULL, AD_ERR_NOMEM, "%s: out of memory reading the file", path);
            }
            buf = p;
            cap = c;
        }
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (got == 0)
            break;
    }
    int err = ferror(f);
    fclose(f);
    if (err) {
        free(buf);
        return ad_fail(NULL, AD_ERR_IO, "%s: read error", path);
    }
    ad_status st = ad_mesh_parse_stl(path, buf, n, scale, out);
    free(buf);
    return st;
}
