/* Suite bed: misuse, walls, packing and zones, settling, determinism, history across
 * neighbour-list rebuilds, clone. */
#include <malloc.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <anchordem/anchordem.h>

#include "bed/bed_internal.h" /* wall geometry (internal) */
#include "suites.h"

static ad_bed *new_bed(ad_bed_def d, int *mat, double G)
{
    ad_bed *b = NULL;
    ck_assert_int_eq(ad_bed_create(&d, &b), AD_OK);
    ad_material_def m = {.shear_modulus_Pa = G, .poisson_ratio = 0.3, .density_kg_m3 = 2500};
    ck_assert_int_eq(ad_bed_add_material(b, &m, mat), AD_OK);
    return b;
}

static int has(const char *msg, const char *word) { return strstr(msg, word) != NULL; }

START_TEST(misuse_returns_documented_status)
{
    ad_bed_def d = ad_bed_def_default();
    int mat;
    ad_bed *b = new_bed(d, &mat, 1e7);
    /* negative radius */
    ad_particle_def p = ad_particle_def_default();
    p.radius_m = -0.002;
    p.material = mat;
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_ERR_INVALID);
    ck_assert_msg(has(ad_bed_errmsg(b), "radius_m") && has(ad_bed_errmsg(b), "> 0"), "%s", ad_bed_errmsg(b));
    ck_assert_uint_eq(ad_bed_count(b), 0);
    /* ν ≥ 0.5 */
    ad_material_def bad = {.shear_modulus_Pa = 1e7, .poisson_ratio = 0.5, .density_kg_m3 = 2500};
    ck_assert_int_eq(ad_bed_add_material(b, &bad, NULL), AD_ERR_INVALID);
    ck_assert_msg(has(ad_bed_errmsg(b), "poisson_ratio") && has(ad_bed_errmsg(b), "0.5"), "%s",
                  ad_bed_errmsg(b));
    /* e outside (0, 1] */
    ad_contact_def c = ad_contact_def_default();
    c.restitution = 0.0;
    ck_assert_int_eq(ad_bed_set_contact(b, mat, mat, &c), AD_ERR_INVALID);
    ck_assert_msg(has(ad_bed_errmsg(b), "restitution") && has(ad_bed_errmsg(b), "(0, 1]"), "%s",
                  ad_bed_errmsg(b));
    c.restitution = 1.2;
    ck_assert_int_eq(ad_bed_set_contact(b, mat, mat, &c), AD_ERR_INVALID);
    c.restitution = 0.5;
    c.sliding_friction = -1;
    ck_assert_int_eq(ad_bed_set_contact(b, mat, mat, &c), AD_ERR_INVALID);
    /* a step above the guard */
    p.radius_m = 0.002;
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    double tr;
    ck_assert_int_eq(ad_bed_rayleigh_time_step(b, &tr), AD_OK);
    ck_assert_int_eq(ad_bed_set_time_step(b, 0.5 * tr), AD_ERR_TIMESTEP);
    ck_assert_msg(has(ad_bed_errmsg(b), "Rayleigh"), "%s", ad_bed_errmsg(b));
    ck_assert_int_eq(ad_bed_set_time_step(b, 0.3 * tr), AD_OK);
    /* the guard also catches a smaller particle added after the step was set */
    p.radius_m = 0.0005;
    p.position_m = (ad_vec3){1, 1, 1};
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    ck_assert_int_eq(ad_bed_step(b, 1), AD_ERR_TIMESTEP);
    ck_assert_int_eq(ad_bed_set_time_step(b, -1), AD_ERR_INVALID);
    /* NULL handles and arguments */
    ck_assert_int_eq(ad_bed_step(NULL, 1), AD_ERR_NULL);
    ck_assert_int_eq(ad_bed_add_particle(NULL, &p, NULL), AD_ERR_NULL);
    ck_assert_int_eq(ad_bed_add_particle(b, NULL, NULL), AD_ERR_NULL);
    ck_assert_int_eq(ad_bed_add_material(b, NULL, NULL), AD_ERR_NULL);
    ck_assert_int_eq(ad_bed_create(&d, NULL), AD_ERR_NULL);
    ck_assert_int_eq(ad_bed_view(NULL, NULL), AD_ERR_NULL);
    ck_assert_int_eq(ad_bed_pack(b, NULL, NULL), AD_ERR_NULL);
    ad_bed_destroy(NULL); /* accepted */
    /* unsafe step allowed only when asked */
    ad_bed_def du = ad_bed_def_default();
    du.allow_unsafe_time_step = 1;
    ad_bed *b2 = new_bed(du, &mat, 1e7);
    p.radius_m = 0.002;
    ck_assert_int_eq(ad_bed_add_particle(b2, &p, NULL), AD_OK);
    ck_assert_int_eq(ad_bed_set_time_step(b2, 0.5 * tr), AD_OK);
    ad_bed_destroy(b2);
    /* bad defs */
    d.threads = -1;
    ad_bed *b3 = (ad_bed *)&d;
    ck_assert_int_eq(ad_bed_create(&d, &b3), AD_ERR_INVALID);
    ck_assert_ptr_null(b3);
    ck_assert_msg(has(ad_last_error(), "threads"), "%s", ad_last_error());
    ad_bed_destroy(b);
}
END_TEST

START_TEST(diverged_state_is_reported_not_written)
{
    ad_bed_def d = ad_bed_def_default();
    d.allow_unsafe_time_step = 1;
    int mat;
    ad_bed *b = new_bed(d, &mat, 1e7);
    ad_particle_def p = ad_particle_def_default();
    p.radius_m = 0.002;
    p.material = mat;
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    p.position_m = (ad_vec3){0, 0, 0}; /* coincident centres: no contact normal exists */
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    ck_assert_int_eq(ad_bed_set_time_step(b, 1e-5), AD_OK);
    ad_status st = AD_OK;
    for (int k = 0; k < 50 && st == AD_OK; k++)
        st = ad_bed_step(b, 1);
    ck_assert_int_eq(st, AD_ERR_DIVERGED);
    ck_assert_msg(has(ad_bed_errmsg(b), "non-finite"), "%s", ad_bed_errmsg(b));
    ck_assert_int_eq(ad_bed_step(b, 1), AD_ERR_DIVERGED); /* stays failed */
    ad_particle_view v;
    ad_bed_view(b, &v);
    ck_assert_int_eq(ad_vtk_write_particles("/tmp/ad_diverged_never.vtu", &v), AD_ERR_DIVERGED);
    ad_bed_destroy(b);
    /* a runaway (finite but absurd) position is caught too */
    b = new_bed(d, &mat, 1e7);
    p.position_m = (ad_vec3){0, 0, 0};
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    ck_assert_int_eq(ad_bed_set_time_step(b, 1e-5), AD_OK);
    ck_assert_int_eq(ad_bed_set_particle_velocity(b, 0, (ad_vec3){1e200, 0, 0}, (ad_vec3){0, 0, 0}), AD_OK);
    ck_assert_int_eq(ad_bed_step(b, 3), AD_ERR_DIVERGED);
    ad_bed_destroy(b);
}
END_TEST

/* A drilled hole widens continuously from the wished-in-place carving: grains at gaps g from
 * a plane (negative: overlapping) are removed when g < clearance − tolerance. */
START_TEST(drilled_hole_is_continuous_in_clearance)
{
    const double R = 1e-3, tol = 1e-5;                         /* m */
    const double gaps[6] = {-2e-5, -5e-6, 0.0, 2e-6, 1e-5, 5e-5}; /* m */
    const double clear[4] = {0.0, 1e-6, 3e-5, 1e-4};           /* m */
    const size_t expect[4] = {1, 1, 5, 6};  /* gaps below c − tol: {-2e-5}, the same, 5, all */
    for (int c = 0; c < 4; c++) {
        ad_bed_def d = ad_bed_def_default();
        int mat;
        ad_bed *b = new_bed(d, &mat, 1e7);
        ad_wall_def w = ad_wall_def_default();
        w.type = AD_WALL_PLANE;
        w.material = mat;
        w.point_m = (ad_vec3){0, 0, 0};
        w.normal = (ad_vec3){0, 0, 1};
        int wid;
        ck_assert_int_eq(ad_bed_add_wall(b, &w, &wid), AD_OK);
        for (int k = 0; k < 6; k++) {
            ad_particle_def p = ad_particle_def_default();
            p.radius_m = R;
            p.material = mat;
            p.position_m = (ad_vec3){3 * R * k, 0, R + gaps[k]};
            ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
        }
        size_t gone = 99;
        ck_assert_int_eq(ad_bed_remove_within(b, wid, clear[c], tol, &gone), AD_OK);
        ck_assert_msg(gone == expect[c], "clearance %g m: %zu removed, expected %zu", clear[c], gone, expect[c]);
        ck_assert_uint_eq(ad_bed_count(b), 6 - expect[c]);
        ck_assert_int_eq(ad_bed_remove_within(b, wid, -1e-6, tol, NULL), AD_ERR_INVALID);
        ad_bed_destroy(b);
    }
}
END_TEST

START_TEST(wall_load_balances_weight)
{
    ad_bed_def d = ad_bed_def_default();
    int mat;
    ad_bed *b = new_bed(d, &mat, 1e7);
    ad_wall_def w = ad_wall_def_default();
    w.type = AD_WALL_BOX;
    w.material = mat;
    w.lo_m = (ad_vec3){0, 0, 0};
    w.hi_m = (ad_vec3){0.03, 0.03, 0.2};
    w.faces_mask = 0x1f;
    int wid;
    ck_assert_int_eq(ad_bed_add_wall(b, &w, &wid), AD_OK);
    double mass = 0;
    for (int k = 0; k < 200; k++) {
        ad_particle_def p = ad_particle_def_default();
        p.radius_m = 0.0015 + 0.0005 * (k % 3);
        p.material = mat;
        p.position_m = (ad_vec3){0.005 + 0.007 * (k % 4), 0.005 + 0.007 * ((k / 4) % 4), 0.005 + 0.008 * (k / 16)};
        ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
        mass += 2500 * 4.0 / 3.0 * 3.14159265358979 * pow(p.radius_m, 3);
    }
    ad_settle_def s = ad_settle_def_default();
    s.ke_relative = 1e-10;
    s.min_time_s = 0.3;
    s.max_time_s = 3.0;
    ck_assert_int_eq(ad_bed_settle(b, &s, NULL), AD_OK);
    ad_vec3 f, t;
    ck_assert_int_eq(ad_bed_wall_load(b, wid, &f, &t), AD_OK);
    /* at rest the box carries the weight: F_z = −m g (force on the wall points down) */
    ck_assert_rel(-f.z, mass * 9.81, 1e-3, "wall load = weight");
    ck_assert_close(f.x, 0, 1e-3 * mass * 9.81, "no net horizontal wall load");
    ad_bed_destroy(b);
}
END_TEST

/* A small random bed with walls and type C rolling for the hash tests. */
static ad_bed *hash_bed(double skin, int sort_every)
{
    ad_bed_def d = ad_bed_def_default();
    d.parallel_min_particles = 0; /* small bed, but really run the parallel loops */
    d.skin_m = skin;
    d.sort_every_rebuilds = sort_every;
    int mat;
    ad_bed *b = new_bed(d, &mat, 1e7);
    ad_contact_def c = ad_contact_def_default();
    c.rolling_model = AD_ROLLING_C;
    c.rolling_friction = 0.2;
    ck_assert_int_eq(ad_bed_set_contact(b, mat, mat, &c), AD_OK);
    ad_wall_def w = ad_wall_def_default();
    w.type = AD_WALL_BOX;
    w.material = mat;
    w.lo_m = (ad_vec3){0, 0, 0};
    w.hi_m = (ad_vec3){0.04, 0.04, 0.2};
    w.faces_mask = 0x1f;
    ck_assert_int_eq(ad_bed_add_wall(b, &w, NULL), AD_OK);
    unsigned long s = 7;
    for (int k = 0; k < 1200; k++) {
        s = s * 6364136223846793005UL + 1442695040888963407UL;
        double u = (double)(s >> 11) / 9007199254740992.0;
        ad_particle_def p = ad_particle_def_default();
        p.radius_m = 0.001 + 0.0008 * u;
        p.material = mat;
        p.position_m = (ad_vec3){0.003 + 0.0045 * (k % 8), 0.003 + 0.0045 * ((k / 8) % 8),
                                 0.003 + 0.0045 * (k / 64)};
        p.velocity_m_s = (ad_vec3){0.3 * (u - 0.5), 0.2 * (0.5 - u), -0.1};
        ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    }
    ck_assert_int_eq(ad_bed_set_time_step(b, 1e-5), AD_OK);
    return b;
}

START_TEST(state_hash_identical_for_1_and_2_threads)
{
    ad_bed *b1 = hash_bed(0, 50), *b2;
    ck_assert_int_eq(ad_bed_clone(b1, &b2), AD_OK);
    ck_assert_int_eq(ad_bed_set_threads(b1, 1), AD_OK);
    ck_assert_int_eq(ad_bed_set_threads(b2, 2), AD_OK);
    ck_assert_int_eq(ad_bed_step(b1, 2000), AD_OK);
    ck_assert_int_eq(ad_bed_step(b2, 2000), AD_OK);
    uint64_t h1, h2;
    ad_bed_state_hash(b1, &h1);
    ad_bed_state_hash(b2, &h2);
    ad_bed_stats s;
    ad_bed_stats_get(b1, &s);
    ck_assert_int_gt(s.rebuilds, 2); /* the run re-sorted and rebuilt lists on the way */
    ck_assert_msg(h1 == h2, "hash 1 thread %016llx != 2 threads %016llx", (unsigned long long)h1,
                  (unsigned long long)h2);
    ad_bed_destroy(b1);
    ad_bed_destroy(b2);
}
END_TEST

START_TEST(history_survives_rebuilds)
{
    /* Different skins rebuild the Verlet list at different times, yet the contact set and
     * the summation order are the same, so with history carried across rebuilds the runs
     * agree bit for bit. (A lost history would change the tangential forces.) */
    ad_bed *a = hash_bed(0.0002, 0), *b = hash_bed(0.002, 0);
    ck_assert_int_eq(ad_bed_step(a, 1500), AD_OK);
    ck_assert_int_eq(ad_bed_step(b, 1500), AD_OK);
    ad_bed_stats sa, sb;
    ad_bed_stats_get(a, &sa);
    ad_bed_stats_get(b, &sb);
    ck_assert_int_gt(sa.rebuilds, sb.rebuilds + 5);
    uint64_t ha, hb;
    ad_bed_state_hash(a, &ha);
    ad_bed_state_hash(b, &hb);
    ck_assert_msg(ha == hb, "skin 0.2 mm (%ld rebuilds) and 2 mm (%ld rebuilds) differ", sa.rebuilds,
                  sb.rebuilds);
    ad_bed_destroy(a);
    ad_bed_destroy(b);
}
END_TEST

START_TEST(settling_5000_comes_to_rest)
{
    ad_bed_def d = ad_bed_def_default();
    int mat;
    ad_bed *b = new_bed(d, &mat, 2e7);
    const double R = 0.002, L = 0.06;
    ad_wall_def w = ad_wall_def_default();
    w.type = AD_WALL_BOX;
    w.material = mat;
    w.lo_m = (ad_vec3){0, 0, 0};
    w.hi_m = (ad_vec3){L, L, 0.3};
    w.faces_mask = 0x1f;
    ck_assert_int_eq(ad_bed_add_wall(b, &w, NULL), AD_OK);
    ad_pack_def p = ad_pack_def_default();
    p.container = ad_region_box((ad_vec3){0, 0, 0}, (ad_vec3){L, L, 0.085});
    p.zones[0].radius = ad_radius_constant(R);
    p.zones[0].material = mat;
    p.count = 5000;
    p.growth_steps = 2000;
    p.relax_steps = 1000;
    ad_pack_report rep;
    ck_assert_int_eq(ad_bed_pack(b, &p, &rep), AD_OK);
    ck_assert_int_eq(rep.inserted[0], 5000);
    ad_settle_def s = ad_settle_def_default();
    ad_settle_report sr;
    ck_assert_int_eq(ad_bed_settle(b, &s, &sr), AD_OK);
    ck_assert(sr.converged);
    ad_bed_stats st;
    ad_bed_stats_get(b, &st);
    ck_assert_msg(st.max_overlap_ratio < 0.01, "largest overlap %.4f R", st.max_overlap_ratio);
    /* solid fraction of the interior (2 d from the side walls, lower 80 % of the height):
     * frictional spheres (μ = 0.5) pack between random loose (≈ 0.55) and random close
     * (≈ 0.64) packing; the peer LIGGGHTS beds with μ = 0.5 give 0.568–0.582 */
    ad_particle_view v;
    ad_bed_view(b, &v);
    double top = 0;
    for (size_t i = 0; i < v.n; i++)
        top = fmax(top, v.z[i]);
    ad_region in = ad_region_box((ad_vec3){4 * R, 4 * R, 4 * R}, (ad_vec3){L - 4 * R, L - 4 * R, 0.8 * top});
    double phi;
    ck_assert_int_eq(ad_bed_solid_fraction(b, &in, 120, &phi), AD_OK);
    ck_assert_msg(phi > 0.55 && phi < 0.64, "solid fraction %.4f", phi);
    ad_bed_destroy(b);
}
END_TEST

START_TEST(two_zone_bed_has_no_voids_at_the_boundary)
{
    ad_bed_def d = ad_bed_def_default();
    d.gravity_m_s2 = (ad_vec3){0, 0, 0};
    int mat;
    ad_bed *b = new_bed(d, &mat, 2e7);
    const double L = 0.12, H = 0.08, F0 = 0.04, F1 = 0.08; /* fine column x, y ∈ [F0, F1] */
    ad_pack_def p = ad_pack_def_default();
    p.container = ad_region_box((ad_vec3){0, 0, 0}, (ad_vec3){L, L, H});
    p.n_zones = 2;
    p.zones[0].region = ad_region_box((ad_vec3){F0, F0, 0}, (ad_vec3){F1, F1, H});
    p.zones[0].radius = ad_radius_constant(0.002);
    p.zones[0].material = mat;
    p.zones[1].region.type = AD_REGION_ALL;
    p.zones[1].radius = ad_radius_constant(0.010);
    p.zones[1].material = mat;
    p.solid_fraction = 0.58;
    p.growth_steps = 2000;
    p.relax_steps = 1000;
    ad_pack_report rep;
    ck_assert_int_eq(ad_bed_pack(b, &p, &rep), AD_OK);
    ck_assert_int_gt(rep.inserted[0], 2000);
    ck_assert_int_gt(rep.inserted[1], 100);
    ad_bed_stats st;
    ad_bed_stats_get(b, &st);
    ck_assert_msg(st.max_overlap_ratio <= p.max_overlap_ratio, "largest overlap %.4f of the smaller radius",
                  st.max_overlap_ratio);
    /* interior of the fine zone vs slabs straddling its boundary (±10 mm, one coarse radius) */
    double phi_in, phi_b[4];
    ad_region in = ad_region_box((ad_vec3){F0 + 0.01, F0 + 0.01, 0.015}, (ad_vec3){F1 - 0.01, F1 - 0.01, H - 0.015});
    ck_assert_int_eq(ad_bed_solid_fraction(b, &in, 80, &phi_in), AD_OK);
    ad_region slab[4] = {
        ad_region_box((ad_vec3){F0 - 0.01, F0, 0.015}, (ad_vec3){F0 + 0.01, F1, H - 0.015}),
        ad_region_box((ad_vec3){F1 - 0.01, F0, 0.015}, (ad_vec3){F1 + 0.01, F1, H - 0.015}),
        ad_region_box((ad_vec3){F0, F0 - 0.01, 0.015}, (ad_vec3){F1, F0 + 0.01, H - 0.015}),
        ad_region_box((ad_vec3){F0, F1 - 0.01, 0.015}, (ad_vec3){F1, F1 + 0.01, H - 0.015})};
    for (int k = 0; k < 4; k++) {
        ck_assert_int_eq(ad_bed_solid_fraction(b, &slab[k], 80, &phi_b[k]), AD_OK);
        /* no voids: the slab is not looser than the interior. It may be denser: there fine
         * grains fill the pockets between coarse ones, and a binary mixture packs denser than
         * either size alone (measured 0.58 vs 0.52). The former two-sided 10 % held only while
         * overlaps of 5 % of the fine radius compressed the fine interior to 0.61. */
        ck_assert_msg(phi_b[k] / phi_in > 0.90 && phi_b[k] < 0.66, "boundary slab %d: %.4f vs interior %.4f",
                      k, phi_b[k], phi_in);
    }
    ck_assert_msg(phi_in > 0.5 && phi_in < 0.64, "fine interior solid fraction %.4f", phi_in);
    /* zone labels: every fine particle started inside the fine column */
    ad_particle_view v;
    ad_bed_view(b, &v);
    size_t n_fine = 0;
    for (size_t i = 0; i < v.n; i++)
        if (v.zone[i] == 0) {
            n_fine++;
            ck_assert_double_eq(v.radius[i], 0.002);
        }
    ck_assert_uint_eq(n_fine, (size_t)rep.inserted[0]);
    ad_bed_destroy(b);
}
END_TEST

/* A stiff two-zone bed (gypsum, G = 1e9 Pa; 2 mm fine grains in an inclined cylinder, 8 mm
 * coarse elsewhere, radius ratio 4): after packing no overlap exceeds the packer's bound,
 * and releasing it under 1 g launches nothing. Before the growth was rate-limited and the
 * relaxation damped to the bound, this bed came out with overlaps of 7.5 % of the fine
 * radius and grains flying at 6–8 m/s. Packing is bit-identical on 1 and 2 threads. */
static ad_bed *stiff_two_zone_bed(int threads, ad_pack_report *rep, ad_status *st)
{
    ad_bed_def d = ad_bed_def_default();
    d.threads = threads;
    d.parallel_min_particles = 1; /* the 2-thread bed really runs on 2 threads */
    ad_bed *b = NULL;
    ck_assert_int_eq(ad_bed_create(&d, &b), AD_OK);
    ad_material_def m = {.shear_modulus_Pa = 1e9, .poisson_ratio = 0.25, .density_kg_m3 = 2300};
    int mat;
    ck_assert_int_eq(ad_bed_add_material(b, &m, &mat), AD_OK);
    ad_contact_def c = ad_contact_def_default();
    c.sliding_friction = 0.6;
    ck_assert_int_eq(ad_bed_set_contact(b, mat, mat, &c), AD_OK);
    const double L = 0.05, H = 0.04; /* box x, y ∈ [−L, L], z ∈ [−H, 0]; fill height z = 0 */
    ad_wall_def w = ad_wall_def_default();
    w.type = AD_WALL_BOX;
    w.material = mat;
    w.lo_m = (ad_vec3){-L, -L, -H};
    w.hi_m = (ad_vec3){L, L, 0.2};
    w.faces_mask = 0x1f; /* open top */
    ck_assert_int_eq(ad_bed_add_wall(b, &w, NULL), AD_OK);
    ad_pack_def p = ad_pack_def_default();
    p.container = ad_region_box((ad_vec3){-L, -L, -H}, (ad_vec3){L, L, 0});
    p.n_zones = 2;
    p.zones[0].region = ad_region_cylinder((ad_vec3){0.03, 0, 0.01}, (ad_vec3){-0.707, 0, -0.707}, 0.006, 0.03);
    p.zones[0].radius = ad_radius_constant(0.002);
    p.zones[0].material = mat;
    p.zones[1].region.type = AD_REGION_ALL;
    p.zones[1].radius = ad_radius_constant(0.008);
    p.zones[1].material = mat;
    *st = ad_bed_pack(b, &p, rep);
    return b;
}

START_TEST(stiff_two_zone_pack_has_small_overlaps_and_stays_put)
{
    const double max_overlap = 0.005; /* of the smaller radius (the brief's bound) */
    const double max_speed_m_s = 0.1; /* after 2000 steps at 1 g */
    ad_pack_report rep;
    ad_status st;
    ad_bed *b = stiff_two_zone_bed(1, &rep, &st);
    ck_assert_msg(st == AD_OK, "%s", ad_bed_errmsg(b));
    ck_assert_int_gt(rep.inserted[0], 20);
    ck_assert_int_gt(rep.inserted[1], 50);
    ck_assert_msg(rep.max_overlap_ratio <= ad_pack_def_default().max_overlap_ratio,
                  "pair overlap %.5f above the packer's bound", rep.max_overlap_ratio);
    ck_assert_msg(rep.max_overlap_ratio < max_overlap, "pair overlap %.5f", rep.max_overlap_ratio);
    ck_assert_msg(rep.max_wall_overlap_ratio < max_overlap, "wall overlap %.5f", rep.max_wall_overlap_ratio);
    ck_assert_int_ge(rep.relax_steps, ad_pack_def_default().relax_steps);
    /* the same bed on 2 threads, bit for bit */
    ad_pack_report rep2;
    ad_status st2;
    ad_bed *b2 = stiff_two_zone_bed(2, &rep2, &st2);
    ck_assert_int_eq(st2, AD_OK);
    uint64_t h1, h2;
    ad_bed_state_hash(b, &h1);
    ad_bed_state_hash(b2, &h2);
    ck_assert_msg(h1 == h2, "packing on 1 and 2 threads differs");
    ad_bed_destroy(b2);
    /* release under 1 g: nothing is launched */
    ck_assert_int_eq(ad_bed_step(b, 2000), AD_OK);
    ad_particle_view v;
    ad_bed_view(b, &v);
    double vmax = 0;
    for (size_t i = 0; i < v.n; i++) {
        vmax = fmax(vmax, sqrt(v.vx[i] * v.vx[i] + v.vy[i] * v.vy[i] + v.vz[i] * v.vz[i]));
        ck_assert_msg(v.z[i] + v.radius[i] <= 0.0 + v.radius[i], "grain %zu at z = %.4f m above the fill height",
                      i, v.z[i]);
    }
    ck_assert_msg(vmax < max_speed_m_s, "largest speed %.3f m/s after release", vmax);
    ad_bed_destroy(b);
}
END_TEST

/* An over-full bed (count chosen for φ = 0.66 > random close packing) cannot relax below the
 * overlap bound: AD_ERR_NOT_CONVERGED naming the bound, with the bed and report filled. */
START_TEST(overfull_pack_is_not_converged)
{
    ad_bed_def d = ad_bed_def_default();
    int mat;
    ad_bed *b = new_bed(d, &mat, 1e8);
    const double R = 0.002, L = 0.02;
    ad_pack_def p = ad_pack_def_default();
    p.container = ad_region_box((ad_vec3){0, 0, 0}, (ad_vec3){L, L, L});
    p.zones[0].radius = ad_radius_constant(R);
    p.zones[0].material = mat;
    p.count = (long)(0.66 * L * L * L / (4.0 / 3.0 * AD_PI * R * R * R));
    p.growth_steps = 1000;
    p.relax_steps = 500;
    p.relax_max_steps = 1000;
    ad_pack_report rep;
    ck_assert_int_eq(ad_bed_pack(b, &p, &rep), AD_ERR_NOT_CONVERGED);
    ck_assert_msg(has(ad_bed_errmsg(b), "max_overlap_ratio") && has(ad_bed_errmsg(b), "jammed"), "%s",
                  ad_bed_errmsg(b));
    ck_assert_uint_eq(ad_bed_count(b), (size_t)p.count);
    ck_assert_int_eq(rep.relax_steps, 1000);
    ck_assert(rep.max_overlap_ratio > p.max_overlap_ratio);
    /* and bad packer settings are refused */
    ad_bed *c = new_bed(d, &mat, 1e8);
    p.count = 10;
    p.max_overlap_ratio = 0;
    ck_assert_int_eq(ad_bed_pack(c, &p, NULL), AD_ERR_INVALID);
    ck_assert_msg(has(ad_bed_errmsg(c), "max_overlap_ratio"), "%s", ad_bed_errmsg(c));
    ad_bed_destroy(b);
    ad_bed_destroy(c);
}
END_TEST

START_TEST(pack_is_reproducible_and_validates)
{
    ad_bed_def d = ad_bed_def_default();
    int mat;
    ad_bed *a = new_bed(d, &mat, 2e7), *b = new_bed(d, &mat, 2e7);
    ad_pack_def p = ad_pack_def_default();
    p.container = ad_region_cylinder((ad_vec3){0, 0, 0}, (ad_vec3){0, 0, 1}, 0.02, 0.03);
    p.zones[0].radius = ad_radius_uniform(0.0015, 0.0025);
    p.zones[0].material = mat;
    p.growth_steps = 500;
    p.relax_steps = 200;
    p.seed = 42;
    ck_assert_int_eq(ad_bed_pack(a, &p, NULL), AD_OK);
    ck_assert_int_eq(ad_bed_pack(b, &p, NULL), AD_OK);
    uint64_t ha, hb;
    ad_bed_state_hash(a, &ha);
    ad_bed_state_hash(b, &hb);
    ck_assert(ha == hb);
    /* every particle inside the cylinder */
    ad_particle_view v;
    ad_bed_view(a, &v);
    for (size_t i = 0; i < v.n; i++) {
        ck_assert(hypot(v.x[i], v.y[i]) + v.radius[i] < 0.02 * 1.01);
        ck_assert(v.radius[i] >= 0.0015 && v.radius[i] <= 0.0025);
    }
    /* packing a bed that already has particles, or a bad fraction, is refused */
    ck_assert_int_eq(ad_bed_pack(a, &p, NULL), AD_ERR_STATE);
    p.solid_fraction = 0.9;
    ad_bed *c = new_bed(d, &mat, 2e7);
    ck_assert_int_eq(ad_bed_pack(c, &p, NULL), AD_ERR_INVALID);
    ck_assert_msg(has(ad_bed_errmsg(c), "solid_fraction"), "%s", ad_bed_errmsg(c));
    ad_bed_destroy(a);
    ad_bed_destroy(b);
    ad_bed_destroy(c);
}
END_TEST

/* A sphere resting in a wall of revolution (funnel, disk) or on a moving piston. */
static double rest_load_z(ad_wall_def w, double R, ad_vec3 x0, ad_vec3 *pos)
{
    ad_bed_def d = ad_bed_def_default();
    int mat;
    ad_bed *b = new_bed(d, &mat, 1e7);
    w.material = mat;
    int wid;
    ck_assert_int_eq(ad_bed_add_wall(b, &w, &wid), AD_OK);
    ad_particle_def p = ad_particle_def_default();
    p.radius_m = R;
    p.material = mat;
    p.position_m = x0;
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    ad_settle_def s = ad_settle_def_default();
    s.ke_relative = 0;
    s.ke_absolute_J = 1e-14;
    s.min_time_s = 0.2;
    ck_assert_int_eq(ad_bed_settle(b, &s, NULL), AD_OK);
    ad_vec3 f, t;
    ad_bed_wall_load(b, wid, &f, &t);
    ad_particle_view v;
    ad_bed_view(b, &v);
    *pos = (ad_vec3){v.x[0], v.y[0], v.z[0]};
    ad_bed_destroy(b);
    return -f.z;
}

START_TEST(walls_of_revolution_hold_a_sphere)
{
    const double R = 0.005, m = 2500 * 4.0 / 3.0 * 3.14159265358979 * R * R * R;
    /* funnel geometry: a 45° cone from radius 3 mm at z = 0 to 30 mm at z = 27 mm; a sphere
     * centred at ρ = 8 mm, z = 10 mm (inside the funnel) lies (z + r0 − ρ)/√2 from the wall */
    ad_wall w;
    memset(&w, 0, sizeof w);
    w.def = ad_wall_def_default();
    w.def.type = AD_WALL_CONE;
    w.def.radius_m = 0.003;
    w.def.radius2_m = 0.030;
    w.def.height_m = 0.027;
    w.point = (ad_vec3){0, 0, 0};
    w.axis = (ad_vec3){0, 0, 1};
    w.enabled = 1;
    ad_wall_hit hit[6];
    const double rho = 0.008, z = 0.010, s2 = sqrt(0.5);
    ad_vec3 c = {rho * 0.6, rho * 0.8, z};
    ck_assert_int_eq(ad_wall_contacts(&w, c, R, hit), 1);
    ck_assert_rel(hit[0].overlap, R - (z + 0.003 - rho) * s2, 1e-12, "overlap with the cone");
    /* the normal points from the wall to the centre: inwards (−ê) and up (+z), at 45° */
    ck_assert_close(hit[0].n.z, s2, 1e-12, "normal z");
    ck_assert_close(hit[0].n.x, -0.6 * s2, 1e-12, "normal x");
    ck_assert_close(hit[0].n.y, -0.8 * s2, 1e-12, "normal y");
    /* the orifice is open: a small sphere on the axis below the cone's start meets nothing */
    ck_assert_int_eq(ad_wall_contacts(&w, (ad_vec3){0, 0, -0.005}, 0.001, hit), 0);
    /* a cylinder shell is two-sided */
    w.def.type = AD_WALL_CYLINDER;
    w.def.radius_m = 0.02;
    ck_assert_int_eq(ad_wall_contacts(&w, (ad_vec3){0.0185, 0, 0.01}, 0.002, hit), 1);
    ck_assert_close(hit[0].n.x, -1, 1e-12, "inside the cylinder: normal inwards");
    ck_assert_int_eq(ad_wall_contacts(&w, (ad_vec3){0.0215, 0, 0.01}, 0.002, hit), 1);
    ck_assert_close(hit[0].n.x, 1, 1e-12, "outside the cylinder: normal outwards");
    ad_vec3 x;
    /* disk of radius 10 mm */
    ad_wall_def disk = ad_wall_def_default();
    disk.type = AD_WALL_DISK;
    disk.point_m = (ad_vec3){0, 0, 0};
    disk.normal = (ad_vec3){0, 0, 1};
    disk.radius_m = 0.01;
    double fz = rest_load_z(disk, R, (ad_vec3){0.002, 0, 0.008}, &x);
    ck_assert_rel(fz, m * 9.81, 1e-3, "disk carries the weight");
    ck_assert_close(x.z, R, 2e-5, "resting on the disk (m)");
}
END_TEST

START_TEST(moving_wall_and_tiny_gravity)
{
    /* free flight under g = 1e-6 g along an oblique direction: velocity Verlet integrates a
     * constant force exactly, x = x0 + v0 t + ½ g t² */
    ad_bed_def d = ad_bed_def_default();
    const double g0 = 9.81e-6;
    d.gravity_m_s2 = (ad_vec3){g0 * 0.6, 0, -g0 * 0.8};
    int mat;
    ad_bed *b = new_bed(d, &mat, 1e7);
    ad_particle_def p = ad_particle_def_default();
    p.radius_m = 0.002;
    p.material = mat;
    p.velocity_m_s = (ad_vec3){0.01, 0.02, 0};
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    ck_assert_int_eq(ad_bed_set_time_step(b, 4e-5), AD_OK);
    ck_assert_int_eq(ad_bed_step(b, 25000), AD_OK);
    ad_particle_view v;
    ad_bed_view(b, &v);
    double t = ad_bed_time(b);
    ck_assert_rel(v.x[0], 0.01 * t + 0.5 * g0 * 0.6 * t * t, 1e-9, "x(t) under 1e-6 g");
    ck_assert_rel(v.z[0], -0.5 * g0 * 0.8 * t * t, 1e-9, "z(t) under 1e-6 g");
    ad_bed_destroy(b);
    /* a piston (plane) moving up at 5 mm/s lifts a resting sphere at its speed */
    d = ad_bed_def_default();
    b = new_bed(d, &mat, 1e7);
    ad_wall_def w = ad_wall_def_default();
    w.material = mat;
    w.velocity_m_s = (ad_vec3){0, 0, 0.005};
    int wid;
    ck_assert_int_eq(ad_bed_add_wall(b, &w, &wid), AD_OK);
    p.velocity_m_s = (ad_vec3){0, 0, 0};
    p.position_m = (ad_vec3){0, 0, 0.002};
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    ck_assert_int_eq(ad_bed_step(b, 40000), AD_OK);
    ad_bed_view(b, &v);
    ad_vec3 wp;
    ad_bed_wall_position(b, wid, &wp);
    ck_assert_rel(wp.z, 0.005 * ad_bed_time(b), 1e-9, "wall moved at its velocity");
    ck_assert_rel(v.vz[0], 0.005, 1e-3, "lifted at the wall's speed");
    ck_assert_close(v.z[0] - wp.z, 0.002, 1e-5, "riding on the wall (m)");
    ad_bed_destroy(b);
}
END_TEST

/* Regression (fuzz_checkpoint, 2026-12-13: a heap overflow in the neighbour-list build): a
 * list that holds rolling springs after its bed stopped using type C (here the contact is
 * switched to no rolling; in the fuzz case a checkpoint said so) must grow them with the
 * other per-pair arrays when the pairs outgrow it. Checked on the allocation itself
 * (glibc's malloc_usable_size), so the test fails without a sanitizer too. */
START_TEST(rolling_springs_grow_with_the_list_after_type_c_is_off)
{
    ad_bed_def d = ad_bed_def_default();
    d.gravity_m_s2 = (ad_vec3){0, 0, 0};
    int mat;
    ad_bed *b = new_bed(d, &mat, 1e7);
    ad_contact_def c = ad_contact_def_default();
    c.rolling_model = AD_ROLLING_C;
    c.rolling_friction = 0.3;
    ck_assert_int_eq(ad_bed_set_contact(b, mat, mat, &c), AD_OK);
    ad_particle_def p = ad_particle_def_default();
    p.material = mat;
    p.radius_m = 0.002;
    const double a = 0.00398; /* spacing: neighbours overlap by 20 µm */
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            for (int k = 0; k < 3; k++) {
                p.position_m = (ad_vec3){i * a, j * a, k * a};
                ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
            }
    ck_assert_int_eq(ad_bed_step(b, 5), AD_OK);
    ck_assert_ptr_nonnull(b->list.mr);
    const size_t cap0 = b->list.cap;
    c.rolling_model = AD_ROLLING_NONE;
    ck_assert_int_eq(ad_bed_set_contact(b, mat, mat, &c), AD_OK);
    /* two blocks of 512 touching grains beside the first, one rebuild each: the lists are
       double-buffered, so the second rebuild fills the one that kept the springs */
    for (int round = 0; round < 2; round++) {
        for (int i = 0; i < 8; i++)
            for (int j = 0; j < 8; j++)
                for (int k = 0; k < 8; k++) {
                    p.position_m = (ad_vec3){0.05 * (round + 1) + i * a, j * a, k * a};
                    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
                }
        ck_assert_int_eq(ad_bed_step(b, 5), AD_OK);
    }
    const ad_nlist *lists[2] = {&b->list, &b->spare};
    int grown = 0;
    for (int k = 0; k < 2; k++) {
        grown |= lists[k]->cap > cap0;
        if (lists[k]->mr)
            ck_assert_uint_ge(malloc_usable_size(lists[k]->mr), 3 * lists[k]->cap * sizeof(double));
    }
    ck_assert_msg(grown, "the list did not outgrow its first capacity (%zu pairs)", cap0);
    ad_energy e;
    ck_assert_int_eq(ad_bed_energy(b, &e), AD_OK);
    ck_assert(isfinite(e.kinetic_J));
    ad_bed_destroy(b);
}
END_TEST

/* Regression (fuzz_checkpoint, 2026-12-13: float-to-integer conversions out of range in the
 * cell grid and the spatial sort): a nanometre grain 1e11 m out lies 5e19 of its cells from
 * the origin, beyond a 64-bit cell index. The grid clamps far cells, so the step is defined
 * (clang's UBSan checks the conversion) and the ordinary pair beside it still meets. */
START_TEST(far_out_tiny_grain_keeps_the_grid_defined)
{
    ad_bed_def d = ad_bed_def_default();
    d.gravity_m_s2 = (ad_vec3){0, 0, 0};
    int mat;
    ad_bed *b = new_bed(d, &mat, 1e7);
    ad_particle_def p = ad_particle_def_default();
    p.material = mat;
    p.radius_m = 0.002;
    p.position_m = (ad_vec3){0, 0, 0};
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    p.position_m = (ad_vec3){0.0039, 0, 0}; /* overlapping by 0.1 mm */
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    p.radius_m = 1e-9;
    p.position_m = (ad_vec3){1e11, -1e11, 1e11};
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    ck_assert_int_eq(ad_bed_sort_spatial(b), AD_OK);
    ck_assert_int_eq(ad_bed_step(b, 3), AD_OK);
    ad_particle_view v;
    ad_bed_view(b, &v);
    int pushed = 0;
    for (size_t i = 0; i < ad_bed_count(b); i++)
        if (v.radius[i] > 1e-3)
            pushed += fabs(v.vx[i]) > 0;
    ck_assert_int_eq(pushed, 2);
    ad_bed_destroy(b);
}
END_TEST

Suite *suite_bed(void)
{
    Suite *s = suite_create("bed");
    TCase *tc = tcase_create("api");
    tcase_set_timeout(tc, AD_TEST_TIMEOUT_S);
    tcase_add_test(tc, misuse_returns_documented_status);
    tcase_add_test(tc, diverged_state_is_reported_not_written);
    tcase_add_test(tc, wall_load_balances_weight);
    tcase_add_test(tc, drilled_hole_is_continuous_in_clearance);
    tcase_add_test(tc, state_hash_identical_for_1_and_2_threads);
    tcase_add_test(tc, history_survives_rebuilds);
    tcase_add_test(tc, pack_is_reproducible_and_validates);
    tcase_add_test(tc, walls_of_revolution_hold_a_sphere);
    tcase_add_test(tc, moving_wall_and_tiny_gravity);
    tcase_add_test(tc, rolling_springs_grow_with_the_list_after_type_c_is_off);
    tcase_add_test(tc, far_out_tiny_grain_keeps_the_grid_defined);
    suite_add_tcase(s, tc);
    TCase *tp = tcase_create("packing");
    tcase_set_timeout(tp, AD_TEST_TIMEOUT_S);
    tcase_add_test(tp, settling_5000_comes_to_rest);
    tcase_add_test(tp, two_zone_bed_has_no_voids_at_the_boundary);
    tcase_add_test(tp, stiff_two_zone_pack_has_small_overlaps_and_stays_put);
    tcase_add_test(tp, overfull_pack_is_not_converged);
    suite_add_tcase(s, tp);
    return s;
}
