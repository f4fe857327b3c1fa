/* Suite checkpoint: a bed (bonded, with walls, shapes and a probe attached) written at step N
 * and read into fresh handles continues bit-identically with the run that never stopped
 * (positions, velocities, angular velocities, forces, bond states, wall loads, probe pose);
 * a read-back bed writes the same bytes again; malformed files (truncated, a flipped byte,
 * wrong magic or version, absurd counts, out-of-range values) are AD_ERR_FORMAT with a
 * message; a failed write leaves the previous checkpoint readable. docs/checkpoints.md. */
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <anchordem/anchordem.h>

#include "bed/bed_internal.h"    /* the state hash reads every array the step uses */
#include "bond/bonds.h"
#include "record/checkpoint_io.h" /* section offsets, checksum repair, the write-failure hook */
#include "suites.h"

/* ---- a state hash over everything a restart must reproduce ---- */
static uint64_t fnv(uint64_t h, const void *p, size_t n)
{
    const unsigned char *s = p;
    for (size_t i = 0; i < n; i++) {
        h ^= s[i];
        h *= 1099511628211ULL;
    }
    return h;
}

static uint64_t state_hash(const ad_bed *b, const ad_probe *p)
{
    uint64_t h = 1469598103934665603ULL;
    const size_t n = b->n;
    const double *arr[] = {b->x, b->y, b->z, b->vx, b->vy, b->vz, b->wx, b->wy, b->wz,
                           b->fx, b->fy, b->fz, b->tx, b->ty, b->tz};
    for (size_t k = 0; k < sizeof arr / sizeof arr[0]; k++)
        h = fnv(h, arr[k], n * sizeof(double));
    h = fnv(h, b->id, n * sizeof(int64_t));
    h = fnv(h, b->whist, n * AD_WALL_SLOTS * 6 * sizeof(double));
    h = fnv(h, &b->time, sizeof b->time);
    h = fnv(h, &b->steps, sizeof b->steps);
    for (int w = 0; w < b->n_wall; w++) {
        ad_vec3 f, t, x;
        ck_assert_int_eq(ad_bed_wall_load(b, w, &f, &t), AD_OK);
        ck_assert_int_eq(ad_bed_wall_position(b, w, &x), AD_OK);
        h = fnv(h, &f, sizeof f);
        h = fnv(h, &t, sizeof t);
        h = fnv(h, &x, sizeof x);
    }
    if (b->bonds) {
        const ad_bonds *bs = b->bonds;
        h = fnv(h, bs->st, bs->n * BS_COUNT * sizeof(double));
        h = fnv(h, bs->alive, bs->n);
        const ad_broken_bond *log;
        size_t nl;
        ck_assert_int_eq(ad_bed_broken_bonds(b, &log, &nl), AD_OK);
        for (size_t k = 0; k < nl; k++) {
            h = fnv(h, &log[k].time_s, sizeof log[k].time_s);
            h = fnv(h, &log[k].position_m, sizeof log[k].position_m);
            h = fnv(h, &log[k].id_a, sizeof log[k].id_a);
            h = fnv(h, &log[k].id_b, sizeof log[k].id_b);
        }
    }
    for (int k = 0; p && k < ad_probe_body_count(p); k++) {
        ad_body_state s;
        ck_assert_int_eq(ad_probe_body_state(p, k, &s), AD_OK);
        h = fnv(h, &s, sizeof s);
    }
    for (int k = 0; p && k < ad_probe_joint_count(p); k++) {
        ad_vec3 f, t;
        ck_assert_int_eq(ad_probe_joint_reaction(p, k, &f, &t), AD_OK);
        h = fnv(h, &f, sizeof f);
        h = fnv(h, &t, sizeof t);
    }
    return h;
}

/* ---- scenes ---- */
/* bond strength (Pa), side wall speed (m/s), random particle speed scale (m/s) and Verlet skin
 * (m) of the bonded scene: bonds break on both sides of the checkpoint, lists are rebuilt
 * (and re-sorted) some hundred times per run */
static const double g_strength = 2e5, g_push = 0.2, g_vel = 0.04, g_skin = 4e-5;
static unsigned long g_lcg = 12345;
static double urand(void)
{
    g_lcg = g_lcg * 6364136223846793005UL + 1442695040888963407UL;
    return (double)(g_lcg >> 11) / 9007199254740992.0;
}

/* A packed, bonded bed of about n particles in a box container, rolling type C, weak bonds
 * (some break), a small Verlet skin and frequent re-sorting (rebuilds on both sides of the
 * checkpoint), random velocities; with a probe (a box body and a rod anchor on a compliant
 * fixed joint, rod carved into the bed) attached and released if probe is non-NULL. */
static ad_bed *bonded_scene(long n, ad_probe **probe)
{
    /* container side: the same packing for any n (solid fraction ≈ 0.40, loose enough for the
       packer's no-overlap guarantee, ad_pack_def.max_overlap_ratio) */
    const double L = 0.022 * cbrt((double)n / 300.0);
    ad_bed_def d = ad_bed_def_default();
    d.parallel_min_particles = 0; /* a small bed, but the parallel loops really run */
    d.skin_m = g_skin;
    d.sort_every_rebuilds = 3;
    ad_bed *b = NULL;
    ck_assert_int_eq(ad_bed_create(&d, &b), AD_OK);
    int soil, steel;
    ad_material_def ms = {.shear_modulus_Pa = 1e8, .poisson_ratio = 0.3, .density_kg_m3 = 2500};
    ad_material_def mt = {.shear_modulus_Pa = 8e10, .poisson_ratio = 0.3, .density_kg_m3 = 7850};
    ck_assert_int_eq(ad_bed_add_material(b, &ms, &soil), AD_OK);
    ck_assert_int_eq(ad_bed_add_material(b, &mt, &steel), AD_OK);
    ad_contact_def c = ad_contact_def_default();
    c.rolling_model = AD_ROLLING_C;
    c.rolling_friction = 0.1;
    ck_assert_int_eq(ad_bed_set_contact(b, soil, soil, &c), AD_OK);
    ad_wall_def w = ad_wall_def_default();
    w.type = AD_WALL_BOX;
    w.material = steel;
    w.lo_m = (ad_vec3){0, 0, 0};
    w.hi_m = (ad_vec3){L, L, 2 * L};
    w.faces_mask = 0x1f;
    ck_assert_int_eq(ad_bed_add_wall(b, &w, NULL), AD_OK);
    ad_pack_def pk = ad_pack_def_default();
    pk.container = ad_region_box((ad_vec3){0, 0, 0}, (ad_vec3){L, L, L});
    pk.zones[0].radius = ad_radius_uniform(0.0012, 0.0018);
    pk.zones[0].material = soil;
    pk.count = n;
    pk.growth_steps = 300;
    pk.relax_steps = 100;
    ck_assert_int_eq(ad_bed_pack(b, &pk, NULL), AD_OK);
    ad_probe *p = NULL;
    if (probe) {
        ck_assert_int_eq(ad_probe_create(&p), AD_OK);
        ad_body_def bd = ad_body_def_default();
        const double hb = 0.004, mb = 0.02;
        bd.mass_kg = mb;
        for (int k = 0; k < 9; k++)
            bd.inertia_kg_m2[k] = k % 4 == 0 ? mb * (2 * hb * hb) / 3.0 : 0.0;
        bd.position_m = (ad_vec3){0.5 * L, 0.5 * L, L + 0.006};
        int body, rod;
        ck_assert_int_eq(ad_probe_add_body(p, &bd, &body), AD_OK);
        const double ma = 0.002, len = 0.012;
        bd.mass_kg = ma;
        bd.inertia_kg_m2[0] = bd.inertia_kg_m2[4] = ma * len * len / 12.0;
        bd.inertia_kg_m2[8] = 0.5 * ma * 1e-6;
        bd.position_m = (ad_vec3){0.5 * L, 0.5 * L, L - 0.004};
        ck_assert_int_eq(ad_probe_add_body(p, &bd, &rod), AD_OK);
        ad_joint_def j = ad_joint_def_default();
        j.type = AD_JOINT_FIXED;
        j.body_a = rod;
        j.body_b = body;
        j.anchor_m = (ad_vec3){0.5 * L, 0.5 * L, L + 0.002};
        j.stiffness_N_m = 2e4;
        j.damping_N_s_m = 5;
        j.rot_stiffness_Nm_rad = 5;
        j.rot_damping_Nm_s_rad = 0.01;
        ck_assert_int_eq(ad_probe_add_joint(p, &j, NULL), AD_OK);
        ad_shape_def sb = ad_shape_def_default();
        sb.type = AD_SHAPE_BOX;
        sb.material = steel;
        sb.half_extent_m = (ad_vec3){hb, hb, hb};
        const ad_quat qi = {1, 0, 0, 0};
        ck_assert_int_eq(ad_probe_add_shape(p, body, &sb, (ad_vec3){0, 0, 0}, qi, NULL), AD_OK);
        ad_shape_def sr = ad_shape_def_default();
        sr.type = AD_SHAPE_ROD;
        sr.material = steel;
        sr.radius_m = 0.001;
        sr.length_m = len;
        sr.tip = AD_TIP_CONE;
        sr.tip_length_m = 0.002;
        const ad_quat down = {0, 1, 0, 0}; /* local +z (root → tip) points down */
        int rs;
        ck_assert_int_eq(ad_probe_add_shape(p, rod, &sr, (ad_vec3){0, 0, 0.5 * len}, down, &rs), AD_OK);
        ck_assert_int_eq(ad_probe_set_gravity(p, (ad_vec3){0, 0, -9.81}), AD_OK);
        ck_assert_int_eq(ad_probe_set_held(p, 1), AD_OK);
        ck_assert_int_eq(ad_probe_attach(p, b), AD_OK);
        for (int k = 1; k < b->n_wall; k++)
            ck_assert_int_eq(ad_bed_remove_overlapping(b, k, 0.0, NULL), AD_OK);
        ck_assert_int_eq(ad_probe_set_body_load(p, body, (ad_vec3){0.02, 0.0, 0.05}, (ad_vec3){0, 0, 1e-5}),
                         AD_OK);
    }
    ad_bond_model_def bm = ad_bond_model_def_default();
    bm.normal_stiffness_N_m3 = 5e9;
    bm.shear_stiffness_N_m3 = 2e9;
    bm.critical_normal_stress_Pa = bm.critical_shear_stress_Pa = g_strength;
    bm.contact_radius_ratio = 1.05;
    bm.weibull_modulus = 3;
    bm.damping_ratio = 0.05;
    ad_bond_model *model = NULL;
    ck_assert_int_eq(ad_bond_model_create(&bm, &model), AD_OK);
    ad_bond_report rep;
    ck_assert_int_eq(ad_bed_form_bonds(b, model, &rep), AD_OK);
    ad_bond_model_destroy(model);
    ck_assert_uint_gt(rep.bonds, 50);
    ck_assert_int_eq(ad_bed_set_time_step(b, 0.2 * rep.critical_step_s), AD_OK);
    for (size_t i = 0; i < ad_bed_count(b); i++) {
        const ad_vec3 v = {g_vel * (urand() - 0.5), g_vel * (urand() - 0.5), g_vel * (urand() - 0.5)};
        const ad_vec3 om = {200 * g_vel * (urand() - 0.5), 200 * g_vel * (urand() - 0.5), 0};
        ck_assert_int_eq(ad_bed_set_particle_velocity(b, i, v, om), AD_OK);
    }
    /* a side wall pushing in: bonds keep breaking */
    ad_wall_def side = ad_wall_def_default();
    side.material = steel;
    side.point_m = (ad_vec3){L, 0, 0};
    side.normal = (ad_vec3){-1, 0, 0};
    side.velocity_m_s = (ad_vec3){-g_push, 0, 0};
    ck_assert_int_eq(ad_bed_add_wall(b, &side, NULL), AD_OK);
    if (p)
        ck_assert_int_eq(ad_probe_set_held(p, 0), AD_OK);
    if (probe)
        *probe = p;
    return b;
}

static char g_dir[64];
static void make_dir(void)
{
    snprintf(g_dir, sizeof g_dir, "/tmp/ad_ckpt_XXXXXX");
    ck_assert(mkdtemp(g_dir) != NULL);
}

static void remove_dir(void)
{
    DIR *d = opendir(g_dir);
    if (d) {
        struct dirent *e;
        char path[512];
        while ((e = readdir(d)) != NULL) {
            if (e->d_name[0] == '.')
                continue;
            snprintf(path, sizeof path, "%s/%s", g_dir, e->d_name);
            remove(path);
        }
        closedir(d);
    }
    remove(g_dir);
}

static unsigned char *slurp(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    ck_assert_msg(f != NULL, "cannot open %s", path);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *d = malloc((size_t)n + 1);
    ck_assert(d != NULL);
    ck_assert_uint_eq(fread(d, 1, (size_t)n, f), (size_t)n);
    fclose(f);
    *size = (size_t)n;
    return d;
}

static void spit(const char *path, const void *d, size_t n)
{
    FILE *f = fopen(path, "wb");
    ck_assert(f != NULL);
    ck_assert_uint_eq(fwrite(d, 1, n, f), n);
    fclose(f);
}

static int has(const char *msg, const char *word) { return strstr(msg, word) != NULL; }

/* ---- restart ---- */
/* 1 if both beds hold the same two-level neighbour list: the Verlet list, the contact list
 * with its history, and the inner skin's state (which decides the next refilter). */
static int same_neighbour_lists(const ad_bed *x, const ad_bed *y)
{
    const ad_cand *cx = &x->cand, *cy = &y->cand;
    const ad_nlist *lx = &x->list, *ly = &y->list;
    if (x->list_valid != y->list_valid || cx->n_rows != cy->n_rows || cx->n_pairs != cy->n_pairs ||
        lx->n_rows != ly->n_rows || lx->n_pairs != ly->n_pairs || x->inner_frac != y->inner_frac ||
        x->inner_step != y->inner_step || x->growth_at_inner != y->growth_at_inner)
        return 0;
    if (!x->list_valid)
        return 1;
    return !memcmp(cx->row_start, cy->row_start, (cx->n_rows + 1) * sizeof(uint32_t)) &&
           !memcmp(cx->partner, cy->partner, cx->n_pairs * sizeof(uint32_t)) &&
           !memcmp(lx->row_start, ly->row_start, (lx->n_rows + 1) * sizeof(uint32_t)) &&
           !memcmp(lx->partner, ly->partner, lx->n_pairs * sizeof(uint32_t)) &&
           !memcmp(lx->touch, ly->touch, lx->n_pairs) && !memcmp(lx->xi, ly->xi, 3 * lx->n_pairs * sizeof(double)) &&
           !memcmp(x->x1, y->x1, x->n * sizeof(double)) && !memcmp(x->y1, y->y1, x->n * sizeof(double)) &&
           !memcmp(x->z1, y->z1, x->n * sizeof(double));
}

START_TEST(bonded_bed_with_probe_restarts_bit_identically)
{
    const long N = 500;
    make_dir();
    char path[128], again[128];
    snprintf(path, sizeof path, "%s/run.adck", g_dir);
    snprintf(again, sizeof again, "%s/again.adck", g_dir);
    ad_probe *pa = NULL, *pr = NULL, *pl = NULL;
    ad_bed *a = bonded_scene(300, &pa), *r = NULL, *l = NULL;
    /* reference: 2N steps in one go on a copy; the run checkpointed at N goes on too */
    ck_assert_int_eq(ad_probe_clone_attached(pa, &r, &pr), AD_OK);
    ck_assert_int_eq(ad_bed_set_threads(r, 1), AD_OK);
    ck_assert_int_eq(ad_bed_set_threads(a, 1), AD_OK);
    const long steps0 = a->steps; /* packing's */
    ck_assert_int_eq(ad_bed_step(r, 2 * N), AD_OK);
    ck_assert_int_eq(ad_bed_step(a, N), AD_OK);
    const long rebuilds_at_n = a->rebuilds;
    ad_bond_counts bc_n;
    ad_bed_bond_counts(a, &bc_n);
    ck_assert_int_eq(ad_checkpoint_write(path, a, pa), AD_OK);
    ck_assert_int_eq(ad_checkpoint_read(path, &l, &pl), AD_OK);
    ck_assert_ptr_nonnull(l);
    ck_assert_ptr_nonnull(pl);
    ck_assert_ptr_eq(ad_probe_bed(pl), l);
    ck_assert_msg(state_hash(l, pl) == state_hash(a, pa), "the state read back differs from the one written");
    ck_assert_msg(same_neighbour_lists(l, a), "the neighbour lists read back differ from those written");
    /* read back and written again: the same bytes (nothing is lost or re-derived differently) */
    ck_assert_int_eq(ad_checkpoint_write(again, l, pl), AD_OK);
    size_t n1, n2;
    unsigned char *f1 = slurp(path, &n1), *f2 = slurp(again, &n2);
    ck_assert_uint_eq(n1, n2);
    ck_assert_msg(memcmp(f1, f2, n1) == 0, "a checkpoint of the read-back bed differs from the original file");
    free(f1);
    free(f2);
    ad_checkpoint_info info;
    ck_assert_int_eq(ad_checkpoint_inspect(path, &info), AD_OK);
    ck_assert_uint_eq(info.particles, ad_bed_count(a));
    ck_assert_int_eq(info.steps, steps0 + N);
    ck_assert_double_eq(info.time_s, ad_bed_time(a));
    ck_assert_int_eq(info.has_probe, 1);
    ck_assert_int_eq(info.probe_bodies, 2);
    ck_assert_uint_eq(info.bonds, bc_n.formed);
    ck_assert_uint_eq(info.file_bytes, n1);
    /* the read-back run on 2 threads, the original on 1: bit-identical all the same */
    ck_assert_int_eq(ad_bed_set_threads(l, 2), AD_OK);
    ck_assert_int_eq(ad_bed_step(a, N), AD_OK);
    ck_assert_int_eq(ad_bed_step(l, N), AD_OK);
    const uint64_t hr = state_hash(r, pr), ha = state_hash(a, pa), hl = state_hash(l, pl);
    ck_assert_msg(ha == hr, "N + N steps differ from 2N steps (%016llx vs %016llx)", (unsigned long long)ha,
                  (unsigned long long)hr);
    ck_assert_msg(hl == hr, "the restarted run differs from the uninterrupted one (%016llx vs %016llx)",
                  (unsigned long long)hl, (unsigned long long)hr);
    ck_assert_msg(same_neighbour_lists(l, r), "the restarted run's neighbour lists differ from the uninterrupted one's");
    ck_assert_int_gt(l->inner_step, steps0 + N); /* the contact list was filtered again after the restart */
    /* the run really exercised what a restart must carry */
    ad_bond_counts bc;
    ad_bed_bond_counts(l, &bc);
    ck_assert_msg(bc.broken_tension + bc.broken_shear > bc_n.broken_tension + bc_n.broken_shear &&
                      bc.intact > 0,
                  "bonds: %zu formed, %zu broken at N, %zu broken at 2N, %zu intact", bc.formed,
                  bc_n.broken_tension + bc_n.broken_shear, bc.broken_tension + bc.broken_shear, bc.intact);
    ck_assert_int_gt(l->rebuilds, rebuilds_at_n + 3); /* with re-sorts every 3 rebuilds */
    ad_vec3 f;
    ck_assert_int_eq(ad_probe_shape_load(pl, 1, &f, NULL), AD_OK);
    ck_assert_msg(f.x != 0 || f.y != 0 || f.z != 0, "the anchor touches no particle");
    ad_probe_destroy(pa);
    ad_probe_destroy(pr);
    ad_probe_destroy(pl);
    ad_bed_destroy(a);
    ad_bed_destroy(r);
    ad_bed_destroy(l);
    remove_dir();
}
END_TEST

/* A bed without probe: a mesh shape moving under a step hook of the caller's, a moving and a
 * disabled wall, fixed particles, an external force, local damping. */
static ad_status spin_shape(ad_bed *b, void *user)
{
    const int wall = *(const int *)user;
    const double t = ad_bed_time(b);
    const ad_vec3 pos = {0.01 + 0.002 * sin(200 * t), 0.01, 0.008};
    const ad_quat q = {cos(50 * t), 0, 0, sin(50 * t)};
    return ad_bed_shape_set_pose(b, wall, pos, q, (ad_vec3){0.4 * cos(200 * t), 0, 0}, (ad_vec3){0, 0, 100});
}

START_TEST(bed_without_probe_restarts_bit_identically)
{
    make_dir();
    char path[128];
    snprintf(path, sizeof path, "%s/bed.adck", g_dir);
    ad_bed_def d = ad_bed_def_default();
    d.parallel_min_particles = 0;
    d.skin_m = 1e-4;
    d.sort_every_rebuilds = 2;
    ad_bed *a = NULL;
    ck_assert_int_eq(ad_bed_create(&d, &a), AD_OK);
    int m;
    ad_material_def md = {.shear_modulus_Pa = 1e7, .poisson_ratio = 0.25, .density_kg_m3 = 2000};
    ck_assert_int_eq(ad_bed_add_material(a, &md, &m), AD_OK);
    ad_contact_def c = ad_contact_def_default();
    c.rolling_model = AD_ROLLING_A;
    c.rolling_friction = 0.05;
    ck_assert_int_eq(ad_bed_set_contact(a, m, m, &c), AD_OK);
    ad_wall_def w = ad_wall_def_default();
    w.type = AD_WALL_BOX;
    w.material = m;
    w.lo_m = (ad_vec3){0, 0, 0};
    w.hi_m = (ad_vec3){0.02, 0.02, 0.05};
    ck_assert_int_eq(ad_bed_add_wall(a, &w, NULL), AD_OK);
    ad_wall_def pl = ad_wall_def_default(); /* a lid pressing down */
    pl.material = m;
    pl.point_m = (ad_vec3){0, 0, 0.03};
    pl.normal = (ad_vec3){0, 0, -1};
    pl.velocity_m_s = (ad_vec3){0, 0, -0.05};
    ck_assert_int_eq(ad_bed_add_wall(a, &pl, NULL), AD_OK);
    ad_wall_def cy = ad_wall_def_default(); /* disabled */
    cy.type = AD_WALL_CYLINDER;
    cy.material = m;
    cy.radius_m = 0.005;
    cy.height_m = 0.01;
    int cyl;
    ck_assert_int_eq(ad_bed_add_wall(a, &cy, &cyl), AD_OK);
    ck_assert_int_eq(ad_bed_wall_set_enabled(a, cyl, 0), AD_OK);
    static const uint32_t tri[36] = {0, 4, 6, 0, 6, 2, 1, 3, 7, 1, 7, 5, 0, 1, 5, 0, 5, 4,
                                     2, 6, 7, 2, 7, 3, 0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6};
    double v[24];
    for (int i = 0; i < 8; i++) {
        v[3 * i] = (i & 1) ? 0.002 : -0.002;
        v[3 * i + 1] = (i & 2) ? 0.002 : -0.002;
        v[3 * i + 2] = (i & 4) ? 0.002 : -0.002;
    }
    ad_mesh *mesh = NULL;
    ck_assert_int_eq(ad_mesh_create(v, 8, tri, 12, &mesh), AD_OK);
    ad_shape_def sd = ad_shape_def_default();
    sd.type = AD_SHAPE_MESH;
    sd.material = m;
    sd.mesh = mesh;
    int shape;
    const ad_quat qi = {1, 0, 0, 0};
    ck_assert_int_eq(ad_bed_add_shape(a, &sd, (ad_vec3){0.01, 0.01, 0.008}, qi, &shape), AD_OK);
    ad_mesh_destroy(mesh);
    for (int k = 0; k < 400; k++) {
        ad_particle_def p = ad_particle_def_default();
        p.radius_m = 0.0008 + 0.0004 * urand();
        p.material = m;
        p.zone = k % 3;
        p.position_m = (ad_vec3){0.0012 + 0.0025 * (k % 7), 0.0012 + 0.0025 * ((k / 7) % 7),
                                 0.0012 + 0.0025 * (k / 49)};
        if (fabs(p.position_m.x - 0.01) < 0.004 && fabs(p.position_m.y - 0.01) < 0.004 &&
            fabs(p.position_m.z - 0.008) < 0.004)
            continue; /* not inside the cube */
        p.velocity_m_s = (ad_vec3){0.2 * (urand() - 0.5), 0.2 * (urand() - 0.5), -0.1};
        size_t i;
        ck_assert_int_eq(ad_bed_add_particle(a, &p, &i), AD_OK);
        if (k < 7)
            ck_assert_int_eq(ad_bed_set_particle_fixed(a, i, 1), AD_OK);
        if (k == 100)
            ck_assert_int_eq(ad_bed_set_particle_force(a, i, (ad_vec3){1e-3, 0, 0}), AD_OK);
    }
    ck_assert_int_eq(ad_bed_set_local_damping(a, 0.1), AD_OK);
    ck_assert_int_eq(ad_bed_set_time_step(a, 2e-6), AD_OK);
    ck_assert_int_eq(ad_bed_set_step_hook(a, spin_shape, &shape), AD_OK);
    ad_bed *r = NULL, *l = NULL;
    ck_assert_int_eq(ad_bed_clone(a, &r), AD_OK);
    ck_assert_int_eq(ad_bed_set_step_hook(r, spin_shape, &shape), AD_OK);
    ck_assert_int_eq(ad_bed_step(r, 1200), AD_OK);
    ck_assert_int_eq(ad_bed_step(a, 600), AD_OK);
    ck_assert_int_eq(ad_checkpoint_write(path, a, NULL), AD_OK);
    ad_probe *none = (ad_probe *)&none; /* set to NULL by the reader: the file has no probe */
    ck_assert_int_eq(ad_checkpoint_read(path, &l, &none), AD_OK);
    ck_assert_ptr_null(none);
    ad_bed_destroy(l); /* a probe out-pointer is optional for a bed alone */
    ck_assert_int_eq(ad_checkpoint_read(path, &l, NULL), AD_OK);
    ck_assert(l->hook == NULL); /* the caller's hook is not saved: install it again */
    ck_assert_int_eq(ad_bed_set_step_hook(l, spin_shape, &shape), AD_OK);
    ck_assert_int_eq(ad_bed_set_threads(l, 2), AD_OK);
    ck_assert_int_eq(ad_bed_step(a, 600), AD_OK);
    ck_assert_int_eq(ad_bed_step(l, 600), AD_OK);
    const uint64_t hr = state_hash(r, NULL), ha = state_hash(a, NULL), hl = state_hash(l, NULL);
    ck_assert_msg(ha == hr, "N + N steps differ from 2N steps");
    ck_assert_msg(hl == hr, "the restarted bed differs from the uninterrupted one");
    ck_assert_msg(same_neighbour_lists(l, r), "the restarted bed's neighbour lists differ from the uninterrupted one's");
    ad_bed_stats s;
    ck_assert_int_eq(ad_bed_stats_get(l, &s), AD_OK);
    ck_assert_int_gt(s.rebuilds, 4);
    ck_assert_uint_gt(s.wall_contacts, 0);
    ad_bed_destroy(a);
    ad_bed_destroy(r);
    ad_bed_destroy(l);
    remove_dir();
}
END_TEST

/* ---- refusal ---- */
/* The read of image (size bytes) must fail with AD_ERR_FORMAT and a message holding word. */
static void expect_format(const char *path, const unsigned char *image, size_t size, const char *word,
                          const char *what)
{
    spit(path, image, size);
    ad_bed *b = (ad_bed *)&b;
    ad_probe *p = (ad_probe *)&p;
    const ad_status st = ad_checkpoint_read(path, &b, &p);
    ck_assert_msg(st == AD_ERR_FORMAT, "%s: status %s, expected AD_ERR_FORMAT (%s)", what, ad_status_name(st),
                  ad_last_error());
    ck_assert_msg(b == NULL && p == NULL, "%s: outputs not NULL after a failure", what);
    ck_assert_msg(has(ad_last_error(), word), "%s: message '%s' lacks '%s'", what, ad_last_error(), word);
    ck_assert_msg(has(ad_last_error(), path), "%s: message '%s' does not name the file", what, ad_last_error());
}

/* A copy of good with the 8 bytes at off set to v (checksums repaired when fix). */
static unsigned char *patched(const unsigned char *good, size_t n, size_t off, const void *v, size_t vn, int fix)
{
    unsigned char *d = malloc(n);
    ck_assert(d != NULL);
    memcpy(d, good, n);
    memcpy(d + off, v, vn);
    if (fix)
        ck_assert_int_eq(ad_ck_fix_checksums(d, n), 0);
    return d;
}

static size_t section_at(const unsigned char *d, size_t n, uint32_t type)
{
    size_t off = 0, len = 0;
    ck_assert_int_eq(ad_ck_find_section(d, n, type, &off, &len), 0);
    return off;
}

START_TEST(malformed_files_are_refused)
{
    make_dir();
    char path[128], bad[128];
    snprintf(path, sizeof path, "%s/good.adck", g_dir);
    snprintf(bad, sizeof bad, "%s/bad.adck", g_dir);
    ad_probe *p = NULL;
    ad_bed *b = bonded_scene(80, &p);
    ck_assert_int_eq(ad_bed_step(b, 20), AD_OK);
    ck_assert_int_eq(ad_checkpoint_write(path, b, p), AD_OK);
    size_t n;
    unsigned char *good = slurp(path, &n);
    /* the good one reads */
    ad_bed *l = NULL;
    ad_probe *lp = NULL;
    ck_assert_int_eq(ad_checkpoint_read(path, &l, &lp), AD_OK);
    ad_probe_destroy(lp);
    ad_bed_destroy(l);
    /* missing file, and a probe file read without a probe out-pointer */
    ck_assert_int_eq(ad_checkpoint_read("/nonexistent/x.adck", &l, &lp), AD_ERR_IO);
    ck_assert_int_eq(ad_checkpoint_read(path, &l, NULL), AD_ERR_INVALID);
    ck_assert(has(ad_last_error(), "probe"));
    ck_assert_ptr_null(l);
    /* truncated anywhere */
    const size_t cuts[] = {0, 5, 8, 47, 48, 100, n / 3, n / 2, n - 17, n - 1};
    for (size_t k = 0; k < sizeof cuts / sizeof cuts[0]; k++)
        expect_format(bad, good, cuts[k], "truncated", "truncated");
    /* data after the end */
    {
        unsigned char *d = malloc(n + 3);
        memcpy(d, good, n);
        memset(d + n, 0, 3);
        expect_format(bad, d, n + 3, "after the end", "trailing bytes");
        free(d);
    }
    /* wrong magic, wrong version, other byte order */
    const unsigned char x = 'X';
    unsigned char *d = patched(good, n, 1, &x, 1, 0);
    expect_format(bad, d, n, "magic", "wrong magic");
    free(d);
    const uint32_t v_next = AD_CK_FORMAT_VERSION + 1; /* a later format */
    char v_word[32];
    snprintf(v_word, sizeof v_word, "version %u", (unsigned)v_next);
    d = patched(good, n, 8, &v_next, 4, 1);
    expect_format(bad, d, n, v_word, "wrong version");
    free(d);
    const uint32_t v_prev = AD_CK_FORMAT_VERSION - 1; /* an earlier one (no Verlet list, no inner skin) */
    snprintf(v_word, sizeof v_word, "version %u", (unsigned)v_prev);
    d = patched(good, n, 8, &v_prev, 4, 1);
    expect_format(bad, d, n, v_word, "earlier version");
    free(d);
    const uint32_t swapped = 0x0D0C0B0Au;
    d = patched(good, n, 12, &swapped, 4, 1);
    expect_format(bad, d, n, "byte order", "other byte order");
    free(d);
    /* a flipped byte anywhere: every header, table and trailer byte, and a sample of the body */
    {
        d = malloc(n);
        size_t tested = 0;
        for (size_t pos = 0; pos < n; pos += (pos < 64 || pos + 600 > n) ? 1 : 97) {
            memcpy(d, good, n);
            d[pos] ^= (unsigned char)(1u << (pos % 8));
            spit(bad, d, n);
            ad_bed *fb = NULL;
            ad_probe *fp = NULL;
            const ad_status st = ad_checkpoint_read(bad, &fb, &fp);
            ck_assert_msg(st == AD_ERR_FORMAT, "flipped byte %zu of %zu: status %s", pos, n, ad_status_name(st));
            ck_assert_ptr_null(fb);
            tested++;
        }
        ck_assert_uint_gt(tested, 600);
        /* body bytes are caught by the checksum */
        memcpy(d, good, n);
        d[n / 2] ^= 0x10;
        expect_format(bad, d, n, "checksum", "flipped body byte");
        free(d);
    }
    /* absurd counts behind valid checksums: refused before any allocation */
    const uint64_t huge = 1000000000000ULL;
    const size_t parts = section_at(good, n, 4 /* AD_CK_BED_PARTICLES */);
    d = patched(good, n, parts, &huge, 8, 1);
    expect_format(bad, d, n, "particle count", "particle count 1e12");
    free(d);
    uint64_t n_part;
    memcpy(&n_part, good + parts, 8);
    const uint64_t more = n_part + 1; /* one particle more than the section holds */
    d = patched(good, n, parts, &more, 8, 1);
    expect_format(bad, d, n, "bed particles", "particle count + 1");
    free(d);
    const size_t list = section_at(good, n, 5 /* AD_CK_BED_LIST */);
    d = patched(good, n, list + 8, &huge, 8, 1);
    expect_format(bad, d, n, "pair count", "pair count 1e12");
    free(d);
    const size_t bonds = section_at(good, n, 6 /* AD_CK_BONDS */);
    d = patched(good, n, bonds + 8 + 8 + 8 + 8 + 8, &huge, 8, 1);
    expect_format(bad, d, n, "bond count", "bond count 1e12");
    free(d);
    const size_t walls = section_at(good, n, 3 /* AD_CK_BED_WALLS */);
    const uint64_t many_walls = 1000;
    d = patched(good, n, walls, &many_walls, 8, 1);
    expect_format(bad, d, n, "wall count", "wall count 1000");
    free(d);
    const size_t probe = section_at(good, n, 7 /* AD_CK_PROBE */);
    const uint64_t many_bodies = 65;
    d = patched(good, n, probe, &many_bodies, 8, 1);
    expect_format(bad, d, n, "body count", "body count 65");
    free(d);
    /* values out of range behind valid checksums */
    const size_t mat0 = parts + 8 + 23 * 8 * (size_t)n_part; /* particle 0's material */
    const int32_t mat99 = 99;
    d = patched(good, n, mat0, &mat99, 4, 1);
    expect_format(bad, d, n, "material", "material index 99");
    free(d);
    const double neg = -1.0; /* particle 0's radius */
    d = patched(good, n, parts + 8 + 15 * 8 * (size_t)n_part, &neg, 8, 1);
    expect_format(bad, d, n, "radius", "negative radius");
    free(d);
    const double nan_v = NAN; /* particle 0's x */
    d = patched(good, n, parts + 8, &nan_v, 8, 1);
    expect_format(bad, d, n, "position", "NaN position");
    free(d);
    const uint32_t far = 0xffffff; /* the first partner of the list */
    d = patched(good, n, list + 8 + 8 + 4 + 4 * (ad_bed_count(b) + 1), &far, 4, 1);
    expect_format(bad, d, n, "partner", "partner out of range");
    free(d);
    const uint32_t unknown_type = 99; /* the first section's table entry, made required */
    uint64_t table;
    memcpy(&table, good + n - 16, 8);
    const uint32_t entry[2] = {unknown_type, 1};
    d = patched(good, n, (size_t)table + 8, entry, 8, 1);
    expect_format(bad, d, n, "unknown", "unknown required section");
    free(d);
    free(good);
    ad_probe_destroy(p);
    ad_bed_destroy(b);
    remove_dir();
}
END_TEST

/* ---- atomic writes ---- */
static int temp_files_left(void)
{
    int k = 0;
    DIR *dd = opendir(g_dir);
    struct dirent *e;
    while (dd && (e = readdir(dd)) != NULL)
        k += strstr(e->d_name, ".tmp") != NULL;
    if (dd)
        closedir(dd);
    return k;
}

START_TEST(failed_write_keeps_the_previous_checkpoint)
{
    make_dir();
    char path[128];
    snprintf(path, sizeof path, "%s/keep.adck", g_dir);
    ad_probe *p = NULL;
    ad_bed *b = bonded_scene(80, &p);
    ck_assert_int_eq(ad_bed_step(b, 10), AD_OK);
    const double t1 = ad_bed_time(b);
    ck_assert_int_eq(ad_checkpoint_write(path, b, p), AD_OK);
    size_t n1;
    unsigned char *before = slurp(path, &n1);
    ck_assert_int_eq(ad_bed_step(b, 10), AD_OK);
    char dry[128];
    snprintf(dry, sizeof dry, "%s/dry.adck", g_dir);
    ck_assert_int_eq(ad_checkpoint_write(dry, b, p), AD_OK); /* the size the next write has */
    size_t nd;
    free(slurp(dry, &nd));
    remove(dry);
    /* a write that fails midway (a full disk, a crash): in the header, in the middle, and at
     * the last byte */
    const long at[] = {10, (long)nd / 2, (long)nd - 1};
    for (size_t k = 0; k < sizeof at / sizeof at[0]; k++) {
        ad_ck_test_fail_after(at[k]);
        const ad_status st = ad_checkpoint_write(path, b, p);
        ad_ck_test_fail_after(-1);
        ck_assert_int_eq(st, AD_ERR_IO);
        ck_assert_msg(has(ad_last_error(), "injected"), "%s", ad_last_error());
        ck_assert_msg(has(ad_bed_errmsg(b), "injected"), "bed message: %s", ad_bed_errmsg(b));
        size_t n2;
        unsigned char *now = slurp(path, &n2);
        ck_assert_uint_eq(n2, n1);
        ck_assert_msg(memcmp(before, now, n1) == 0, "the previous checkpoint changed (failure at %ld)", at[k]);
        free(now);
        ck_assert_int_eq(temp_files_left(), 0);
        ad_checkpoint_info info;
        ck_assert_int_eq(ad_checkpoint_inspect(path, &info), AD_OK);
        ck_assert_double_eq(info.time_s, t1);
    }
    /* a folder that does not exist */
    ck_assert_int_eq(ad_checkpoint_write("/nonexistent_dir_ad/x.adck", b, p), AD_ERR_IO);
    /* a good write replaces it */
    ck_assert_int_eq(ad_checkpoint_write(path, b, p), AD_OK);
    ad_checkpoint_info info;
    ck_assert_int_eq(ad_checkpoint_inspect(path, &info), AD_OK);
    ck_assert_double_eq(info.time_s, ad_bed_time(b));
    ck_assert_int_eq(temp_files_left(), 0);
    free(before);
    ad_probe_destroy(p);
    ad_bed_destroy(b);
    remove_dir();
}
END_TEST

/* Beds that never stepped: empty, materials only, particles without a time step. */
START_TEST(unstepped_beds_round_trip)
{
    make_dir();
    char path[128];
    snprintf(path, sizeof path, "%s/empty.adck", g_dir);
    ad_bed_def d = ad_bed_def_default();
    ad_bed *b = NULL, *l = NULL;
    ck_assert_int_eq(ad_bed_create(&d, &b), AD_OK);
    for (int stage = 0; stage < 3; stage++) {
        if (stage == 1) {
            ad_material_def m = {.shear_modulus_Pa = 1e7, .poisson_ratio = 0.3, .density_kg_m3 = 2000};
            ck_assert_int_eq(ad_bed_add_material(b, &m, NULL), AD_OK);
        }
        if (stage == 2)
            for (int k = 0; k < 5; k++) {
                ad_particle_def p = ad_particle_def_default();
                p.radius_m = 0.001;
                p.position_m = (ad_vec3){0.003 * k, 0, 0.001};
                ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
            }
        ck_assert_int_eq(ad_checkpoint_write(path, b, NULL), AD_OK);
        ck_assert_msg(ad_checkpoint_read(path, &l, NULL) == AD_OK, "stage %d: %s", stage, ad_last_error());
        ck_assert_uint_eq(ad_bed_count(l), ad_bed_count(b));
        if (stage == 2) { /* both derive the same automatic time step and step alike */
            ck_assert_int_eq(ad_bed_step(b, 50), AD_OK);
            ck_assert_int_eq(ad_bed_step(l, 50), AD_OK);
            ck_assert(state_hash(b, NULL) == state_hash(l, NULL));
        }
        ad_bed_destroy(l);
    }
    ad_bed_destroy(b);
    remove_dir();
}
END_TEST

/* ---- misuse ---- */
static ad_status write_from_hook(ad_bed *b, void *user)
{
    *(ad_status *)user = ad_checkpoint_write("/tmp/ad_ckpt_never.adck", b, NULL);
    return AD_OK;
}

START_TEST(misuse)
{
    ad_probe *p = NULL;
    ad_bed *b = bonded_scene(80, &p), *other = NULL;
    ck_assert_int_eq(ad_checkpoint_write(NULL, b, NULL), AD_ERR_NULL);
    ck_assert_int_eq(ad_checkpoint_write("/tmp/x", NULL, NULL), AD_ERR_NULL);
    ck_assert_int_eq(ad_checkpoint_read(NULL, &other, NULL), AD_ERR_NULL);
    ck_assert_int_eq(ad_checkpoint_read("/tmp/x", NULL, NULL), AD_ERR_NULL);
    ck_assert_int_eq(ad_checkpoint_inspect(NULL, NULL), AD_ERR_NULL);
    /* a probe attached to another bed */
    ck_assert_int_eq(ad_bed_clone(b, &other), AD_OK);
    ck_assert_int_eq(ad_checkpoint_write("/tmp/ad_ckpt_never.adck", other, p), AD_ERR_INVALID);
    ck_assert(has(ad_bed_errmsg(other), "not attached"));
    /* from inside a step hook: the arrays are not current */
    ad_status inside = AD_OK;
    ck_assert_int_eq(ad_bed_set_step_hook(other, write_from_hook, &inside), AD_OK);
    ck_assert_int_eq(ad_bed_step(other, 1), AD_OK);
    ck_assert_int_eq(inside, AD_ERR_STATE);
    ck_assert(has(ad_last_error(), "hook"));
    FILE *f = fopen("/tmp/ad_ckpt_never.adck", "rb");
    ck_assert_ptr_null(f);
    ad_probe_destroy(p);
    ad_bed_destroy(b);
    ad_bed_destroy(other);
}
END_TEST

Suite *suite_checkpoint(void)
{
    Suite *s = suite_create("checkpoint");
    TCase *tc = tcase_create("checkpoint");
    tcase_set_timeout(tc, AD_TEST_TIMEOUT_S);
    tcase_add_test(tc, bonded_bed_with_probe_restarts_bit_identically);
    tcase_add_test(tc, bed_without_probe_restarts_bit_identically);
    tcase_add_test(tc, malformed_files_are_refused);
    tcase_add_test(tc, failed_write_keeps_the_previous_checkpoint);
    tcase_add_test(tc, unstepped_beds_round_trip);
    tcase_add_test(tc, misuse);
    suite_add_tcase(s, tc);
    return s;
}
