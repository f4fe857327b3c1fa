/* Suite shapes: rigid shapes (rods with tips, disks, caps, boxes, meshes) against analytic
 * Hertz, poses and rotations, Newton's third law for moving shapes, the step hook, the
 * wall-near bookkeeping of shapes moved by a hook, the STL reader and mesh volumes, clone. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <anchordem/anchordem.h>

#include "bed/bed_internal.h" /* particle torques (Newton's third law check) */
#include "suites.h"

#define HERTZ_TOL 0.02      /* relative, brief's acceptance for the Hertz force */
#define NEWTON3_TOL 1e-12   /* relative to the load's scale */
#define DIR_TOL 1e-9        /* 1 − cos(angle) between force and expected normal */

static const double G_P = 1e7, NU_P = 0.3, RHO_P = 2500;   /* particle */
static const double G_S = 79e9, NU_S = 0.3, RHO_S = 7850;  /* steel shape */
static const double R_P = 0.002;                            /* particle radius, m */

/* E* = 1/((1 − ν₁²)/E₁ + (1 − ν₂²)/E₂), E = 2G(1 + ν) */
static double e_star(void)
{
    const double e1 = 2 * G_P * (1 + NU_P), e2 = 2 * G_S * (1 + NU_S);
    return 1.0 / ((1 - NU_P * NU_P) / e1 + (1 - NU_S * NU_S) / e2);
}

static double hertz(double r_eff, double delta)
{
    return 4.0 / 3.0 * e_star() * sqrt(r_eff) * pow(delta, 1.5);
}

static ad_bed *rig(double skin, int *pm, int *sm)
{
    ad_bed_def d = ad_bed_def_default();
    d.gravity_m_s2 = (ad_vec3){0, 0, 0};
    d.skin_m = skin;
    ad_bed *b = NULL;
    ck_assert_int_eq(ad_bed_create(&d, &b), AD_OK);
    ad_material_def p = {.shear_modulus_Pa = G_P, .poisson_ratio = NU_P, .density_kg_m3 = RHO_P};
    ad_material_def s = {.shear_modulus_Pa = G_S, .poisson_ratio = NU_S, .density_kg_m3 = RHO_S};
    ck_assert_int_eq(ad_bed_add_material(b, &p, pm), AD_OK);
    ck_assert_int_eq(ad_bed_add_material(b, &s, sm), AD_OK);
    return b;
}

static ad_vec3 add(ad_vec3 a, ad_vec3 b) { return (ad_vec3){a.x + b.x, a.y + b.y, a.z + b.z}; }
static ad_vec3 sub(ad_vec3 a, ad_vec3 b) { return (ad_vec3){a.x - b.x, a.y - b.y, a.z - b.z}; }
static ad_vec3 scale(ad_vec3 a, double s) { return (ad_vec3){a.x * s, a.y * s, a.z * s}; }
static double dot(ad_vec3 a, ad_vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static double norm(ad_vec3 a) { return sqrt(dot(a, a)); }
static ad_vec3 cross(ad_vec3 a, ad_vec3 b)
{
    return (ad_vec3){a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
static ad_vec3 unit(ad_vec3 a) { return scale(a, 1.0 / norm(a)); }

/* v' = q v q* = v + 2w (u × v) + 2 u × (u × v) */
static ad_vec3 qrot(ad_quat q, ad_vec3 v)
{
    const ad_vec3 u = {q.x, q.y, q.z};
    const ad_vec3 t = scale(cross(u, v), 2.0);
    return add(add(v, scale(t, q.w)), cross(u, t));
}

static ad_quat qaxis(ad_vec3 axis, double angle)
{
    const ad_vec3 u = unit(axis);
    const double s = sin(0.5 * angle);
    return (ad_quat){cos(0.5 * angle), u.x * s, u.y * s, u.z * s};
}

static const ad_quat Q_ID = {1, 0, 0, 0};

/* Presses a resting particle (centre pl in the shape's local frame) against the shape and
 * checks the force against Hertz with R* = r_eff at overlap delta, along the local normal
 * nl, with the identity pose at the origin and with a rotated, shifted pose. Returns the
 * larger relative error. */
static double press(ad_shape_def d, ad_vec3 pl, ad_vec3 nl, double r_eff, double delta,
                    const char *what)
{
    const ad_quat qs[2] = {Q_ID, qaxis((ad_vec3){1, 2, 3}, 0.7)};
    const ad_vec3 os[2] = {{0, 0, 0}, {0.1, -0.2, 0.3}};
    double worst = 0.0;
    for (int k = 0; k < 2; k++) {
        int pm, sm, wid;
        ad_bed *b = rig(0, &pm, &sm);
        d.material = sm;
        ck_assert_int_eq(ad_bed_add_shape(b, &d, os[k], qs[k], &wid), AD_OK);
        ad_particle_def p = ad_particle_def_default();
        p.radius_m = R_P;
        p.material = pm;
        p.position_m = add(os[k], qrot(qs[k], pl));
        ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
        ck_assert_int_eq(ad_bed_step(b, 0), AD_OK); /* forces at the current state */
        ad_particle_view v;
        ad_bed_view(b, &v);
        const ad_vec3 f = {v.fx[0], v.fy[0], v.fz[0]};
        const double ref = hertz(r_eff, delta);
        const double err = fabs(norm(f) / ref - 1.0);
        ck_assert_msg(err <= HERTZ_TOL, "%s (pose %d): |F| = %.9g N, Hertz %.9g N, rel. error %.3g",
                      what, k, norm(f), ref, err);
        const ad_vec3 nw = qrot(qs[k], nl);
        ck_assert_msg(1.0 - dot(f, nw) / norm(f) <= DIR_TOL, "%s (pose %d): force not along the normal",
                      what, k);
        ad_vec3 fw, tw;
        ck_assert_int_eq(ad_bed_wall_load(b, wid, &fw, &tw), AD_OK);
        ck_assert_msg(norm(add(fw, f)) <= NEWTON3_TOL * norm(f), "%s: wall load != −F", what);
        if (err > worst)
            worst = err;
        if (getenv("AD_TEST_VERBOSE"))
            fprintf(stderr, "%-22s pose %d: |F| = %.12g N, Hertz %.12g N, rel. error %.2e\n", what, k,
                    norm(f), ref, err);
        ad_bed_destroy(b);
    }
    return worst;
}

static const double DELTA = 0.01 * 0.002; /* overlap 1 % of the radius, m */

START_TEST(rod_side_tip_and_end_match_hertz)
{
    ad_shape_def d = ad_shape_def_default();
    d.type = AD_SHAPE_ROD;
    d.radius_m = 0.005;
    d.length_m = 0.05;
    d.tip = AD_TIP_CONE;
    d.tip_length_m = 0.01;
    /* (a) cylindrical side: R* = R_p (geometry treated as locally flat, EDEM parity) */
    press(d, (ad_vec3){0.005 + R_P - DELTA, 0, 0.02}, (ad_vec3){1, 0, 0}, R_P, DELTA, "rod side");
    /* (b) cone tip: the closest point is the apex, a point contact: R* = R_p */
    press(d, (ad_vec3){0, 0, 0.05 + R_P - DELTA}, (ad_vec3){0, 0, 1}, R_P, DELTA, "cone apex");
    /* (c) flat root end and a flat tip end */
    press(d, (ad_vec3){0.001, 0.001, -(R_P - DELTA)}, (ad_vec3){0, 0, -1}, R_P, DELTA, "root end");
    d.tip = AD_TIP_FLAT;
    press(d, (ad_vec3){-0.002, 0.001, 0.05 + R_P - DELTA}, (ad_vec3){0, 0, 1}, R_P, DELTA, "flat tip");
    /* hemisphere tip on the axis: sphere–sphere, R* = R_p a/(R_p + a) */
    d.tip = AD_TIP_HEMISPHERE;
    press(d, (ad_vec3){0, 0, 0.05 + R_P - DELTA}, (ad_vec3){0, 0, 1}, R_P * 0.005 / (R_P + 0.005),
          DELTA, "hemisphere tip");
}
END_TEST

START_TEST(disk_box_and_cap_match_hertz)
{
    ad_shape_def d = ad_shape_def_default();
    /* (d) disk contact face z = −thickness */
    d.type = AD_SHAPE_DISK;
    d.radius_m = 0.02;
    d.length_m = 0.004;
    press(d, (ad_vec3){0.005, -0.003, -0.004 - (R_P - DELTA)}, (ad_vec3){0, 0, -1}, R_P, DELTA, "disk face");
    /* (e) box face and box edge (R* = R_p) */
    d = ad_shape_def_default();
    d.type = AD_SHAPE_BOX;
    d.half_extent_m = (ad_vec3){0.01, 0.02, 0.03};
    press(d, (ad_vec3){0.002, -0.005, 0.03 + R_P - DELTA}, (ad_vec3){0, 0, 1}, R_P, DELTA, "box face");
    const ad_vec3 e = unit((ad_vec3){1, 1, 0});
    press(d, add((ad_vec3){0.01, 0.02, 0.004}, scale(e, R_P - DELTA)), e, R_P, DELTA, "box edge");
    /* (f) spherical cap at its pole: sphere–sphere with the cap's sphere radius */
    d = ad_shape_def_default();
    d.type = AD_SHAPE_CAP;
    d.sphere_radius_m = 0.02;
    d.cap_height_m = 0.005;
    press(d, (ad_vec3){0, 0, -0.005 - (R_P - DELTA)}, (ad_vec3){0, 0, -1}, R_P * 0.02 / (R_P + 0.02),
          DELTA, "cap pole");
    /* and off the pole, along a sphere radius */
    const ad_vec3 c = {0, 0, 0.02 - 0.005}, u = unit((ad_vec3){0.2, 0.1, -1});
    press(d, add(c, scale(u, 0.02 + R_P - DELTA)), u, R_P * 0.02 / (R_P + 0.02), DELTA, "cap slope");
}
END_TEST

/* Cube of side 2h centred at the origin: vertex i = (±h, ±h, ±h) from bits x + 2y + 4z;
 * 12 triangles, counter-clockwise seen from outside. */
static const uint32_t CUBE_TRI[36] = {0, 4, 6, 0, 6, 2, 1, 3, 7, 1, 7, 5, 0, 1, 5, 0, 5, 4,
                                      2, 6, 7, 2, 7, 3, 0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6};
static void cube_vertices(double h, ad_vec3 off, double v[24])
{
    for (int i = 0; i < 8; i++) {
        v[3 * i] = off.x + ((i & 1) ? h : -h);
        v[3 * i + 1] = off.y + ((i & 2) ? h : -h);
        v[3 * i + 2] = off.z + ((i & 4) ? h : -h);
    }
}

START_TEST(mesh_cube_matches_hertz_once)
{
    double v[24];
    cube_vertices(0.01, (ad_vec3){0, 0, 0}, v);
    ad_mesh *m = NULL;
    ck_assert_int_eq(ad_mesh_create(v, 8, CUBE_TRI, 12, &m), AD_OK);
    ck_assert_uint_eq(ad_mesh_triangle_count(m), 12);
    ad_shape_def d = ad_shape_def_default();
    d.type = AD_SHAPE_MESH;
    d.mesh = m;
    /* (g) a face, off the diagonal, then on the diagonal seam of the face's two triangles and
     * at its centre (both triangles give the same closest point: one contact), an edge
     * shared by two faces, and a corner shared by five triangles */
    press(d, (ad_vec3){0.003, -0.004, 0.01 + R_P - DELTA}, (ad_vec3){0, 0, 1}, R_P, DELTA, "mesh face");
    press(d, (ad_vec3){0.004, 0.004, 0.01 + R_P - DELTA}, (ad_vec3){0, 0, 1}, R_P, DELTA, "mesh seam");
    press(d, (ad_vec3){0, 0, 0.01 + R_P - DELTA}, (ad_vec3){0, 0, 1}, R_P, DELTA, "mesh face centre");
    const ad_vec3 e = unit((ad_vec3){0, 1, 1});
    press(d, add((ad_vec3){0.002, 0.01, 0.01}, scale(e, R_P - DELTA)), e, R_P, DELTA, "mesh edge");
    const ad_vec3 c = unit((ad_vec3){1, 1, 1});
    press(d, add((ad_vec3){0.01, 0.01, 0.01}, scale(c, R_P - DELTA)), c, R_P, DELTA, "mesh corner");
    /* near a convex edge, over one face: the other face's edge point is not a second contact */
    press(d, (ad_vec3){0.0095, 0.003, 0.01 + R_P - DELTA}, (ad_vec3){0, 0, 1}, R_P, DELTA,
          "mesh face near edge");
    ad_mesh_destroy(m);
}
END_TEST

START_TEST(mesh_concave_corner_gives_two_contacts)
{
    /* an L-shaped floor + wall (open mesh): a particle in the corner touches both */
    const double v[] = {-0.02, -0.02, 0, 0.02, -0.02, 0, 0.02, 0.02, 0, -0.02, 0.02, 0,
                        -0.02, -0.02, 0.04, -0.02, 0.02, 0.04};
    /* floor (normal +z): 0 1 2, 0 2 3; wall x = −0.02 (normal +x): 0 3 5, 0 5 4 */
    const uint32_t t[] = {0, 1, 2, 0, 2, 3, 0, 3, 5, 0, 5, 4};
    ad_mesh *m = NULL;
    ck_assert_int_eq(ad_mesh_create(v, 6, t, 4, &m), AD_OK);
    int pm, sm;
    ad_bed *b = rig(0, &pm, &sm);
    ad_shape_def d = ad_shape_def_default();
    d.type = AD_SHAPE_MESH;
    d.mesh = m;
    d.material = sm;
    ck_assert_int_eq(ad_bed_add_shape(b, &d, (ad_vec3){0, 0, 0}, Q_ID, NULL), AD_OK);
    ad_particle_def p = ad_particle_def_default();
    p.radius_m = R_P;
    p.material = pm;
    p.position_m = (ad_vec3){-0.02 + R_P - DELTA, 0.001, R_P - DELTA};
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    ck_assert_int_eq(ad_bed_step(b, 0), AD_OK);
    ad_particle_view pv;
    ad_bed_view(b, &pv);
    ck_assert_rel(pv.fx[0], hertz(R_P, DELTA), HERTZ_TOL, "corner: force from the wall");
    ck_assert_rel(pv.fz[0], hertz(R_P, DELTA), HERTZ_TOL, "corner: force from the floor");
    ad_bed_destroy(b);
    ad_mesh_destroy(m);
}
END_TEST

/* ---- moving shape: Newton's third law ---- */
typedef struct mover {
    int wall;
    ad_vec3 p0, v;
    double omega_z;
    long calls;
    double last_time;
    long fail_at;  /* > 0: return AD_ERR_CANCELLED on this call */
    int times_ok;
} mover;

static ad_status move_hook(ad_bed *b, void *user)
{
    mover *m = user;
    m->calls++;
    const double t = ad_bed_time(b);
    if (m->calls > 1 && !(t > m->last_time))
        m->times_ok = 0;
    m->last_time = t;
    if (m->fail_at > 0 && m->calls == m->fail_at)
        return AD_ERR_CANCELLED;
    if (m->wall < 0)
        return AD_OK;
    /* pose for the force evaluation that ends this step, at t_n + Δt */
    const double t1 = t + ad_bed_time_step(b);
    const ad_quat q = qaxis((ad_vec3){0, 0, 1}, m->omega_z * t1);
    return ad_bed_shape_set_pose(b, m->wall, add(m->p0, scale(m->v, t1)), q, m->v,
                                 (ad_vec3){0, 0, m->omega_z});
}

START_TEST(moving_shape_obeys_newtons_third_law)
{
    int pm, sm, wid;
    ad_bed *b = rig(0, &pm, &sm);
    ad_shape_def d = ad_shape_def_default();
    d.type = AD_SHAPE_BOX;
    d.material = sm;
    d.half_extent_m = (ad_vec3){0.005, 0.005, 0.005};
    mover mv = {0, {-(0.005 + R_P + 0.0005), 0, 0}, {0.1, 0, 0}, 2.0, 0, 0, 0, 1};
    ck_assert_int_eq(ad_bed_add_shape(b, &d, mv.p0, Q_ID, &wid), AD_OK);
    mv.wall = wid;
    ad_particle_def p = ad_particle_def_default();
    p.radius_m = R_P;
    p.material = pm;
    p.position_m = (ad_vec3){0, 0.002, 0.001};
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    /* a constant push towards the box keeps the particle in contact */
    const ad_vec3 fext = {-0.02, 0.0, 0.0};
    ck_assert_int_eq(ad_bed_set_particle_force(b, 0, fext), AD_OK);
    ck_assert_int_eq(ad_bed_set_step_hook(b, move_hook, &mv), AD_OK);
    int contacts = 0;
    double worst_f = 0, worst_t = 0, max_ft = 0;
    for (int s = 0; s < 600; s++) {
        ck_assert_int_eq(ad_bed_step(b, 1), AD_OK);
        ad_vec3 fw, tw, o;
        ad_quat q;
        ad_bed_wall_load(b, wid, &fw, &tw);
        ad_bed_shape_pose(b, wid, &o, &q);
        /* the contact force: total minus the external push */
        const ad_vec3 f = sub((ad_vec3){b->fx[0], b->fy[0], b->fz[0]}, fext);
        const ad_vec3 tp = {b->tx[0], b->ty[0], b->tz[0]};
        if (norm(f) == 0)
            continue;
        contacts++;
        const ad_vec3 x = {b->x[0], b->y[0], b->z[0]};
        /* torque about the shape's origin: −((x − o) × F + T_p) */
        const ad_vec3 tref = scale(add(cross(sub(x, o), f), tp), -1.0);
        const double ef = norm(add(fw, f)) / norm(f);
        const double et = norm(sub(tw, tref)) / (norm(f) * norm(sub(x, o)));
        worst_f = fmax(worst_f, ef);
        worst_t = fmax(worst_t, et);
        max_ft = fmax(max_ft, fabs(f.y) + fabs(f.z));
    }
    ck_assert_int_gt(contacts, 300);
    ck_assert_msg(max_ft > 0, "the spinning box should load the particle tangentially");
    ck_assert_msg(worst_f <= NEWTON3_TOL, "wall force vs −F: rel. %.3g", worst_f);
    ck_assert_msg(worst_t <= NEWTON3_TOL, "wall torque vs −(r × F + T): rel. %.3g", worst_t);
    ck_assert_int_eq(mv.calls, 600);
    ck_assert_msg(b->x[0] > 0.0005, "the particle was pushed (x = %g m)", b->x[0]);
    ad_bed_destroy(b);
}
END_TEST

static ad_status count_hook(ad_bed *b, void *user)
{
    mover *m = user;
    /* bed time t_n = (number of earlier calls) × Δt, accumulated like the bed does */
    if (ad_bed_time(b) != m->last_time)
        m->times_ok = 0;
    m->last_time += ad_bed_time_step(b);
    m->calls++;
    if (m->fail_at > 0 && m->calls == m->fail_at)
        return AD_ERR_CANCELLED;
    return AD_OK;
}

static ad_bed *two_particles(int *sm)
{
    int pm;
    ad_bed *b = rig(0, &pm, sm);
    ad_shape_def d = ad_shape_def_default();
    d.type = AD_SHAPE_ROD;
    d.material = *sm;
    d.radius_m = 0.003;
    d.length_m = 0.03;
    ck_assert_int_eq(ad_bed_add_shape(b, &d, (ad_vec3){0, 0, 0}, Q_ID, NULL), AD_OK);
    for (int k = 0; k < 2; k++) {
        ad_particle_def p = ad_particle_def_default();
        p.radius_m = R_P;
        p.material = pm;
        p.position_m = (ad_vec3){0.003 + R_P - 1e-5 + 0.0041 * k, 0.0001 * k, 0.01};
        p.velocity_m_s = (ad_vec3){-0.05, 0.02, 0.01 * k};
        ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    }
    ck_assert_int_eq(ad_bed_set_time_step(b, 2e-5), AD_OK);
    return b;
}

START_TEST(hook_called_once_per_step_and_errors_stop)
{
    int sm;
    ad_bed *b = two_particles(&sm), *ref = NULL;
    ck_assert_int_eq(ad_bed_clone(b, &ref), AD_OK);
    mover mv = {-1, {0, 0, 0}, {0, 0, 0}, 0, 0, 0.0, 0, 1};
    ck_assert_int_eq(ad_bed_set_step_hook(b, count_hook, &mv), AD_OK);
    ck_assert_int_eq(ad_bed_step(b, 10), AD_OK);
    ck_assert_int_eq(ad_bed_step(b, 5), AD_OK);
    ck_assert_int_eq(mv.calls, 15);
    ck_assert_msg(mv.times_ok, "the hook saw bed times other than t_n");
    /* a hook does not change the trajectory (same operations, same order) */
    ck_assert_int_eq(ad_bed_step(ref, 15), AD_OK);
    uint64_t h1, h2;
    ad_bed_state_hash(b, &h1);
    ad_bed_state_hash(ref, &h2);
    ck_assert_msg(h1 == h2, "hooked and plain runs differ");
    /* an error on the 4th call of the next run stops it after 3 steps, at a consistent state */
    mv.fail_at = 15 + 4;
    ck_assert_int_eq(ad_bed_step(b, 10), AD_ERR_CANCELLED);
    ck_assert_int_eq(mv.calls, 19);
    ck_assert_msg(strstr(ad_bed_errmsg(b), "hook") != NULL, "%s", ad_bed_errmsg(b));
    ck_assert_int_eq(ad_bed_step(ref, 3), AD_OK);
    ck_assert_double_eq(ad_bed_time(b), ad_bed_time(ref));
    ad_bed_state_hash(b, &h1);
    ad_bed_state_hash(ref, &h2);
    ck_assert_msg(h1 == h2, "state after the failing hook is not the state after 3 steps");
    /* the run goes on from there */
    mv.fail_at = 0;
    ck_assert_int_eq(ad_bed_step(b, 7), AD_OK);
    ck_assert_int_eq(ad_bed_step(ref, 7), AD_OK);
    ad_bed_state_hash(b, &h1);
    ad_bed_state_hash(ref, &h2);
    ck_assert_msg(h1 == h2, "runs differ after resuming");
    /* the clone has no hook */
    ad_bed *c = NULL;
    ck_assert_int_eq(ad_bed_clone(b, &c), AD_OK);
    const long before = mv.calls;
    ck_assert_int_eq(ad_bed_step(c, 3), AD_OK);
    ck_assert_int_eq(mv.calls, before);
    /* settle steps through ad_bed_step: the hook runs at every one of its steps */
    ad_settle_def sd = ad_settle_def_default();
    sd.ke_absolute_J = 1e30; /* converge at the first check */
    sd.min_time_s = 0;
    sd.check_interval_s = 10 * ad_bed_time_step(b);
    ad_settle_report rep;
    ck_assert_int_eq(ad_bed_settle(b, &sd, &rep), AD_OK);
    ck_assert_int_eq(mv.calls - before, rep.steps);
    ck_assert_int_eq(ad_bed_set_step_hook(b, NULL, NULL), AD_OK);
    ad_bed_destroy(c);
    ad_bed_destroy(b);
    ad_bed_destroy(ref);
}
END_TEST

/* Hook of the wall-near test: at step 20 a rod far from the particle is turned about its
 * root so that its side lands on the particle (a pure rotation); at step 120 a box jumps from
 * far below to touch the particle's side (a pure translation). */
typedef struct jumper {
    int rod, box;
    long calls;
} jumper;

static ad_status jump_hook(ad_bed *b, void *user)
{
    jumper *j = user;
    j->calls++;
    const ad_vec3 zero = {0, 0, 0};
    if (j->calls == 20) /* rod along +z at (0.01, 0, 0) → along −x: side over the particle */
        return ad_bed_shape_set_pose(b, j->rod, (ad_vec3){0.05, 0, 0.003 + R_P - 1e-5}, qaxis((ad_vec3){0, 1, 0}, -0.5 * AD_PI), zero, zero);
    if (j->calls == 120)
        return ad_bed_shape_set_pose(b, j->box, (ad_vec3){0.005 + R_P - 1e-5, 0, 0}, Q_ID, zero, zero);
    return AD_OK;
}

static uint64_t jump_run(double skin, double *speed)
{
    int pm, sm;
    ad_bed *b = rig(skin, &pm, &sm);
    ad_shape_def rod = ad_shape_def_default();
    rod.type = AD_SHAPE_ROD;
    rod.material = sm;
    rod.radius_m = 0.003;
    rod.length_m = 0.1;
    ad_shape_def box = ad_shape_def_default();
    box.type = AD_SHAPE_BOX;
    box.material = sm;
    box.half_extent_m = (ad_vec3){0.005, 0.005, 0.005};
    jumper j = {0, 0, 0};
    ck_assert_int_eq(ad_bed_add_shape(b, &rod, (ad_vec3){0.05, 0, 0.003 + R_P - 1e-5}, Q_ID, &j.rod), AD_OK);
    ck_assert_int_eq(ad_bed_add_shape(b, &box, (ad_vec3){0.0, 0, -0.04}, Q_ID, &j.box), AD_OK);
    ad_particle_def p = ad_particle_def_default();
    p.radius_m = R_P;
    p.material = pm;
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    ck_assert_int_eq(ad_bed_set_time_step(b, 2e-5), AD_OK);
    ck_assert_int_eq(ad_bed_set_step_hook(b, jump_hook, &j), AD_OK);
    ck_assert_int_eq(ad_bed_step(b, 300), AD_OK);
    uint64_t h;
    ad_bed_state_hash(b, &h);
    ad_particle_view v;
    ad_bed_view(b, &v);
    *speed = sqrt(v.vx[0] * v.vx[0] + v.vy[0] * v.vy[0] + v.vz[0] * v.vz[0]);
    ad_bed_destroy(b);
    return h;
}

START_TEST(shapes_moved_by_a_hook_keep_wall_near_flags)
{
    double s1, s2;
    const uint64_t h1 = jump_run(0.0, &s1);    /* auto skin, 1 mm: wall-near margin 1.5 mm */
    const uint64_t h2 = jump_run(1.0, &s2);    /* every particle always near every wall */
    ck_assert_msg(s1 > 1e-3, "the jumping shapes should have hit the particle (v = %g m/s)", s1);
    ck_assert_msg(h1 == h2, "auto skin (v = %.9g m/s) and huge skin (v = %.9g m/s) differ", s1, s2);
}
END_TEST

START_TEST(shape_results_identical_for_1_and_2_threads)
{
    uint64_t h[2];
    for (int k = 0; k < 2; k++) {
        ad_bed_def d = ad_bed_def_default();
        d.parallel_min_particles = 0;
        ad_bed *b = NULL;
        ck_assert_int_eq(ad_bed_create(&d, &b), AD_OK);
        ad_material_def pm = {.shear_modulus_Pa = G_P, .poisson_ratio = NU_P, .density_kg_m3 = RHO_P};
        ad_material_def smd = {.shear_modulus_Pa = G_S, .poisson_ratio = NU_S, .density_kg_m3 = RHO_S};
        int p, s;
        ad_bed_add_material(b, &pm, &p);
        ad_bed_add_material(b, &smd, &s);
        double v[24];
        cube_vertices(0.01, (ad_vec3){0.02, 0.02, 0.01}, v);
        ad_mesh *m = NULL;
        ck_assert_int_eq(ad_mesh_create(v, 8, CUBE_TRI, 12, &m), AD_OK);
        ad_shape_def sd = ad_shape_def_default();
        sd.type = AD_SHAPE_MESH;
        sd.mesh = m;
        sd.material = s;
        ck_assert_int_eq(ad_bed_add_shape(b, &sd, (ad_vec3){0, 0, 0}, qaxis((ad_vec3){0, 0, 1}, 0.3), NULL), AD_OK);
        ad_mesh_destroy(m);
        sd = ad_shape_def_default();
        sd.type = AD_SHAPE_ROD;
        sd.tip = AD_TIP_CONE;
        sd.tip_length_m = 0.01;
        sd.radius_m = 0.004;
        sd.length_m = 0.04;
        sd.material = s;
        ck_assert_int_eq(ad_bed_add_shape(b, &sd, (ad_vec3){0.02, 0.02, 0.06}, qaxis((ad_vec3){1, 0, 0}, AD_PI), NULL), AD_OK);
        ad_wall_def w = ad_wall_def_default();
        w.material = s;
        ck_assert_int_eq(ad_bed_add_wall(b, &w, NULL), AD_OK);
        for (int i = 0; i < 600; i++) {
            ad_particle_def pd = ad_particle_def_default();
            pd.radius_m = 0.0015;
            pd.material = p;
            pd.position_m = (ad_vec3){0.002 + 0.0035 * (i % 12), 0.002 + 0.0035 * ((i / 12) % 12),
                                      0.025 + 0.0035 * (i / 144)};
            const double ax = pd.position_m.x - 0.02, ay = pd.position_m.y - 0.02;
            if (ax * ax + ay * ay < 0.006 * 0.006)
                continue; /* not inside the rod */
            pd.velocity_m_s = (ad_vec3){0.01 * (i % 3 - 1), 0.01 * (i % 5 - 2), -1.0};
            ck_assert_int_eq(ad_bed_add_particle(b, &pd, NULL), AD_OK);
        }
        ck_assert_int_eq(ad_bed_set_threads(b, k + 1), AD_OK);
        ck_assert_int_eq(ad_bed_step(b, 400), AD_OK);
        ad_bed_state_hash(b, &h[k]);
        ad_bed_destroy(b);
    }
    ck_assert_msg(h[0] == h[1], "1 and 2 threads differ");
}
END_TEST

START_TEST(shape_validation_names_the_parameter)
{
    int pm, sm;
    ad_bed *b = rig(0, &pm, &sm);
    ad_shape_def d = ad_shape_def_default();
    d.material = sm;
#define BAD(stmt, word)                                                                            \
    do {                                                                                           \
        ad_shape_def e = d;                                                                        \
        stmt;                                                                                      \
        ck_assert_int_eq(ad_bed_add_shape(b, &e, (ad_vec3){0, 0, 0}, Q_ID, NULL), AD_ERR_INVALID); \
        ck_assert_msg(strstr(ad_bed_errmsg(b), word) != NULL, "%s", ad_bed_errmsg(b));             \
    } while (0)
    d.type = AD_SHAPE_ROD;
    d.radius_m = 0.003;
    d.length_m = 0.03;
    BAD(e.radius_m = 0, "radius_m");
    BAD(e.length_m = -1, "length_m");
    BAD((e.tip = AD_TIP_CONE, e.tip_length_m = 0), "tip_length_m");
    BAD((e.tip = AD_TIP_CONE, e.tip_length_m = 0.031), "tip_length_m");
    BAD((e.tip = AD_TIP_HEMISPHERE, e.length_m = 0.002), "length_m");
    BAD(e.material = 7, "material");
    BAD(e.type = 9, "type");
    d.type = AD_SHAPE_DISK;
    BAD(e.length_m = 0, "thickness");
    d.type = AD_SHAPE_CAP;
    d.sphere_radius_m = 0.01;
    d.cap_height_m = 0.02;
    BAD((void)0, "cap_height_m");
    BAD(e.sphere_radius_m = 0, "sphere_radius_m");
    d.type = AD_SHAPE_BOX;
    d.half_extent_m = (ad_vec3){0.01, 0, 0.01};
    BAD((void)0, "half_extent_m");
    d.type = AD_SHAPE_MESH;
    d.mesh = NULL;
    BAD((void)0, "mesh");
#undef BAD
    /* pose calls */
    d = ad_shape_def_default();
    d.material = sm;
    d.radius_m = 0.003;
    d.length_m = 0.03;
    int wid;
    ck_assert_int_eq(ad_bed_add_shape(b, &d, (ad_vec3){0, 0, 0}, (ad_quat){1.1, 0, 0, 0}, &wid), AD_ERR_INVALID);
    ck_assert_int_eq(ad_bed_add_shape(b, &d, (ad_vec3){0, 0, 0}, (ad_quat){1 + 1e-8, 0, 0, 0}, &wid), AD_OK);
    ad_quat q;
    ad_vec3 o;
    ck_assert_int_eq(ad_bed_shape_pose(b, wid, &o, &q), AD_OK);
    ck_assert_double_eq(q.w, 1.0); /* renormalised */
    const ad_vec3 z = {0, 0, 0};
    ck_assert_int_eq(ad_bed_shape_set_pose(b, wid, (ad_vec3){NAN, 0, 0}, Q_ID, z, z), AD_ERR_INVALID);
    ck_assert_int_eq(ad_bed_shape_set_pose(b, wid, z, (ad_quat){0, 0, 0, 0}, z, z), AD_ERR_INVALID);
    ck_assert_int_eq(ad_bed_shape_set_pose(b, wid + 1, z, Q_ID, z, z), AD_ERR_INVALID);
    ck_assert_int_eq(ad_bed_wall_set_velocity(b, wid, (ad_vec3){1, 0, 0}), AD_ERR_INVALID);
    ad_wall_def w = ad_wall_def_default();
    w.material = sm;
    int plane;
    ck_assert_int_eq(ad_bed_add_wall(b, &w, &plane), AD_OK);
    ck_assert_int_eq(ad_bed_shape_set_pose(b, plane, z, Q_ID, z, z), AD_ERR_INVALID);
    ck_assert_int_eq(ad_bed_shape_pose(b, plane, &o, &q), AD_ERR_INVALID);
    w.type = AD_WALL_SHAPE;
    ck_assert_int_eq(ad_bed_add_wall(b, &w, NULL), AD_ERR_INVALID);
    ad_bed_destroy(b);
}
END_TEST

/* ---- meshes and STL ---- */
static void tmp_path(char *buf, size_t n, const char *tag)
{
    snprintf(buf, n, "/tmp/ad_test_shapes_%d_%s.stl", (int)getpid(), tag);
}

static void write_file(const char *path, const void *data, size_t n)
{
    FILE *f = fopen(path, "wb");
    ck_assert_ptr_nonnull(f);
    ck_assert_uint_eq(fwrite(data, 1, n, f), n);
    fclose(f);
}

/* ASCII STL of the cube of side 2h at off (with a chosen facet broken by edit, if any). */
static char *ascii_cube(double h, ad_vec3 off)
{
    double v[24];
    cube_vertices(h, off, v);
    size_t cap = 8192, len = 0;
    char *s = malloc(cap);
    len += (size_t)snprintf(s + len, cap - len, "solid cube\n");
    for (int t = 0; t < 12; t++) {
        len += (size_t)snprintf(s + len, cap - len, "  facet normal 0 0 0\n    outer loop\n");
        for (int c = 0; c < 3; c++) {
            const double *p = v + 3 * CUBE_TRI[3 * t + c];
            len += (size_t)snprintf(s + len, cap - len, "      vertex %.17g %.17g %.17g\n", p[0], p[1], p[2]);
        }
        len += (size_t)snprintf(s + len, cap - len, "    endloop\n  endfacet\n");
    }
    snprintf(s + len, cap - len, "endsolid cube\n");
    return s;
}

static unsigned char *binary_cube(double h, ad_vec3 off, size_t *n)
{
    double v[24];
    cube_vertices(h, off, v);
    *n = 84 + 50 * 12;
    unsigned char *d = calloc(1, *n);
    memcpy(d, "solid binary header that starts like ASCII", 43);
    d[80] = 12;
    for (int t = 0; t < 12; t++)
        for (int c = 0; c < 3; c++)
            for (int k = 0; k < 3; k++) {
                float f = (float)v[3 * CUBE_TRI[3 * t + c] + k];
                memcpy(d + 84 + 50 * t + 12 + 12 * c + 4 * k, &f, 4); /* little-endian host */
            }
    return d;
}

START_TEST(stl_cube_round_trip_and_volume)
{
    const double h = 0.5;
    const ad_vec3 off = {1.0, 2.0, -3.0};
    /* mesh from arrays */
    double v[24];
    cube_vertices(h, off, v);
    ad_mesh *m = NULL;
    ck_assert_int_eq(ad_mesh_create(v, 8, CUBE_TRI, 12, &m), AD_OK);
    double vol;
    ad_vec3 c;
    ck_assert_int_eq(ad_mesh_volume(m, &vol, &c), AD_OK);
    ck_assert_rel(vol, 1.0, 1e-12, "cube volume (arrays)");
    ck_assert_close(c.x, 1.0, 1e-12, "centroid x");
    ck_assert_close(c.y, 2.0, 1e-12, "centroid y");
    ck_assert_close(c.z, -3.0, 1e-12, "centroid z");
    ad_mesh_destroy(m);
    /* ASCII, in millimetres */
    char path[128];
    tmp_path(path, sizeof path, "ascii");
    char *a = ascii_cube(500, (ad_vec3){1000, 2000, -3000});
    write_file(path, a, strlen(a));
    ck_assert_int_eq(ad_mesh_read_stl(path, 1e-3, &m), AD_OK);
    ck_assert_uint_eq(ad_mesh_triangle_count(m), 12);
    ck_assert_int_eq(ad_mesh_volume(m, &vol, &c), AD_OK);
    ck_assert_rel(vol, 1.0, 1e-12, "cube volume (ASCII STL, mm)");
    ck_assert_close(c.z, -3.0, 1e-12, "ASCII centroid z");
    ad_mesh_destroy(m);
    free(a);
    remove(path);
    /* binary whose header begins with "solid" */
    size_t n;
    unsigned char *bin = binary_cube(h, off, &n);
    tmp_path(path, sizeof path, "binary");
    write_file(path, bin, n);
    ck_assert_int_eq(ad_mesh_read_stl(path, 1.0, &m), AD_OK);
    ck_assert_int_eq(ad_mesh_volume(m, &vol, &c), AD_OK);
    ck_assert_rel(vol, 1.0, 1e-12, "cube volume (binary STL)");
    ck_assert_close(c.y, 2.0, 1e-12, "binary centroid y");
    ad_mesh_destroy(m);
    free(bin);
    remove(path);
    /* an inside-out cube has negative volume: refused */
    uint32_t flip[36];
    for (int t = 0; t < 12; t++) {
        flip[3 * t] = CUBE_TRI[3 * t];
        flip[3 * t + 1] = CUBE_TRI[3 * t + 2];
        flip[3 * t + 2] = CUBE_TRI[3 * t + 1];
    }
    ck_assert_int_eq(ad_mesh_create(v, 8, flip, 12, &m), AD_OK);
    ck_assert_int_eq(ad_mesh_volume(m, &vol, &c), AD_ERR_STATE);
    ad_mesh_destroy(m);
    /* create validation */
    const uint32_t bad_idx[3] = {0, 1, 8}, degen[3] = {0, 1, 1};
    ck_assert_int_eq(ad_mesh_create(v, 8, bad_idx, 1, &m), AD_ERR_INVALID);
    ck_assert_int_eq(ad_mesh_create(v, 8, degen, 1, &m), AD_ERR_INVALID);
    ck_assert_msg(strstr(ad_last_error(), "triangle 0") != NULL, "%s", ad_last_error());
    ck_assert_int_eq(ad_mesh_create(v, 8, CUBE_TRI, 0, &m), AD_ERR_INVALID);
    ck_assert_ptr_null(m);
}
END_TEST

/* Replaces the first occurrence of from by to in s (same buffer, to no longer than from + 16). */
static char *edited(const char *s, const char *from, const char *to)
{
    const char *p = strstr(s, from);
    ck_assert_ptr_nonnull(p);
    char *r = malloc(strlen(s) + strlen(to) + 1);
    memcpy(r, s, (size_t)(p - s));
    strcpy(r + (p - s), to);
    strcat(r, p + strlen(from));
    return r;
}

static void expect_format(const char *path, const void *data, size_t n, const char *word,
                          const char *what)
{
    write_file(path, data, n);
    ad_mesh *m = (ad_mesh *)1;
    const ad_status st = ad_mesh_read_stl(path, 1.0, &m);
    ck_assert_msg(st == AD_ERR_FORMAT, "%s: status %s (%s)", what, ad_status_name(st), ad_last_error());
    ck_assert_ptr_null(m);
    ck_assert_msg(strstr(ad_last_error(), word) != NULL, "%s: message lacks '%s': %s", what, word,
                  ad_last_error());
    ck_assert_msg(strstr(ad_last_error(), path) != NULL, "%s: message lacks the file: %s", what,
                  ad_last_error());
}

START_TEST(stl_malformed_files_are_format_errors)
{
    char path[128];
    tmp_path(path, sizeof path, "bad");
    char *a = ascii_cube(0.5, (ad_vec3){0, 0, 0});
    char *e;
    /* truncated in the middle of facet 3 (line 1 + 7 × 3 + 4 = line 26 is its 2nd vertex) */
    e = strdup(a);
    {
        char *p = e;
        for (int line = 1; line < 26; line++)
            p = strchr(p, '\n') + 1;
        *p = '\0';
    }
    expect_format(path, e, strlen(e), "line 26", "truncated ASCII");
    free(e);
    /* bad keyword on line 3 */
    e = edited(a, "outer loop", "outer lop");
    expect_format(path, e, strlen(e), "line 3", "bad keyword");
    free(e);
    /* non-finite and malformed numbers on line 4 */
    e = edited(a, "vertex -0.5", "vertex 1e999");
    expect_format(path, e, strlen(e), "line 4", "overflowing number");
    free(e);
    e = edited(a, "vertex -0.5", "vertex nan");
    expect_format(path, e, strlen(e), "line 4", "NaN");
    free(e);
    e = edited(a, "vertex -0.5", "vertex -0.5.1");
    expect_format(path, e, strlen(e), "line 4", "malformed number");
    free(e);
    /* degenerate facet 0 (its second vertex made equal to its first): facet at line 2 */
    e = edited(a, "vertex -0.5 -0.5 0.5\n", "vertex -0.5 -0.5 -0.5\n");
    expect_format(path, e, strlen(e), "facet 0", "degenerate ASCII facet");
    free(e);
    /* no endsolid */
    e = edited(a, "endsolid cube\n", "");
    expect_format(path, e, strlen(e), "line", "missing endsolid");
    free(e);
    /* trailing junk after endsolid */
    e = edited(a, "endsolid cube\n", "endsolid cube\nfacet\n");
    expect_format(path, e, strlen(e), "line 87", "junk after endsolid");
    free(e);
    /* no facets */
    expect_format(path, "solid empty\nendsolid empty\n", strlen("solid empty\nendsolid empty\n"), "line",
                  "no facets");
    /* neither ASCII nor a binary header */
    expect_format(path, "hello", 5, "truncated", "short junk");
    expect_format(path, "", 0, "truncated", "empty file");
    free(a);
    /* binary: wrong count, truncated, non-finite, degenerate */
    size_t n;
    unsigned char *bin = binary_cube(0.5, (ad_vec3){0, 0, 0}, &n);
    bin[80] = 13;
    expect_format(path, bin, n, "13 facets", "binary wrong count");
    bin[80] = 12;
    expect_format(path, bin, n - 7, "12 facets", "binary truncated");
    {
        unsigned char *c = malloc(n);
        memcpy(c, bin, n);
        const float nan_f = NAN;
        memcpy(c + 84 + 50 * 5 + 12 + 4, &nan_f, 4);
        expect_format(path, c, n, "facet 5", "binary NaN");
        memcpy(c, bin, n);
        memcpy(c + 84 + 50 * 7 + 24, c + 84 + 50 * 7 + 12, 12); /* vertex 2 = vertex 1 */
        expect_format(path, c, n, "facet 7", "binary degenerate");
        free(c);
    }
    bin[80] = 0;
    expect_format(path, bin, 84, "0 facets", "binary without facets");
    free(bin);
    /* scale and missing files */
    ad_mesh *m = NULL;
    ck_assert_int_eq(ad_mesh_read_stl(path, 0.0, &m), AD_ERR_INVALID);
    ck_assert_msg(strstr(ad_last_error(), "scale") != NULL, "%s", ad_last_error());
    ck_assert_int_eq(ad_mesh_read_stl(path, -1e-3, &m), AD_ERR_INVALID);
    remove(path);
    ck_assert_int_eq(ad_mesh_read_stl(path, 1.0, &m), AD_ERR_IO);
}
END_TEST

START_TEST(clone_copies_shapes)
{
    int pm, sm, wid;
    ad_bed *b = rig(0, &pm, &sm);
    double v[24];
    cube_vertices(0.01, (ad_vec3){0, 0, 0}, v);
    ad_mesh *m = NULL;
    ck_assert_int_eq(ad_mesh_create(v, 8, CUBE_TRI, 12, &m), AD_OK);
    ad_shape_def d = ad_shape_def_default();
    d.type = AD_SHAPE_MESH;
    d.mesh = m;
    d.material = sm;
    const ad_quat q = qaxis((ad_vec3){1, 1, 0}, 0.4);
    const ad_vec3 o = {0.01, 0.02, 0.03};
    ck_assert_int_eq(ad_bed_add_shape(b, &d, o, q, &wid), AD_OK);
    ad_mesh_destroy(m); /* the bed holds its own copy */
    ad_particle_def p = ad_particle_def_default();
    p.radius_m = R_P;
    p.material = pm;
    p.position_m = add(o, qrot(q, (ad_vec3){0.001, 0.002, -(0.01 + R_P - DELTA)}));
    ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    ad_bed *c = NULL;
    ck_assert_int_eq(ad_bed_clone(b, &c), AD_OK);
    ad_bed_destroy(b); /* the clone's mesh is its own */
    ad_vec3 oc;
    ad_quat qc;
    ck_assert_int_eq(ad_bed_shape_pose(c, wid, &oc, &qc), AD_OK);
    ck_assert_double_eq(oc.y, o.y);
    ck_assert_double_eq(qc.x, q.x);
    ck_assert_int_eq(ad_bed_step(c, 0), AD_OK);
    ad_vec3 f;
    ck_assert_int_eq(ad_bed_wall_load(c, wid, &f, NULL), AD_OK);
    ck_assert_rel(norm(f), hertz(R_P, DELTA), HERTZ_TOL, "clone: mesh face force");
    ad_bed *c2 = NULL;
    ck_assert_int_eq(ad_bed_clone(c, &c2), AD_OK);
    ck_assert_int_eq(ad_bed_step(c, 50), AD_OK);
    ck_assert_int_eq(ad_bed_step(c2, 50), AD_OK);
    uint64_t h1, h2;
    ad_bed_state_hash(c, &h1);
    ad_bed_state_hash(c2, &h2);
    ck_assert_msg(h1 == h2, "clone diverges from its source");
    ad_bed_destroy(c);
    ad_bed_destroy(c2);
}
END_TEST

Suite *suite_shapes(void)
{
    Suite *s = suite_create("shapes");
    TCase *tc = tcase_create("shapes");
    tcase_set_timeout(tc, AD_TEST_TIMEOUT_S);
    tcase_add_test(tc, rod_side_tip_and_end_match_hertz);
    tcase_add_test(tc, disk_box_and_cap_match_hertz);
    tcase_add_test(tc, mesh_cube_matches_hertz_once);
    tcase_add_test(tc, mesh_concave_corner_gives_two_contacts);
    tcase_add_test(tc, moving_shape_obeys_newtons_third_law);
    tcase_add_test(tc, hook_called_once_per_step_and_errors_stop);
    tcase_add_test(tc, shapes_moved_by_a_hook_keep_wall_near_flags);
    tcase_add_test(tc, shape_results_identical_for_1_and_2_threads);
    tcase_add_test(tc, shape_validation_names_the_parameter);
    tcase_add_test(tc, stl_cube_round_trip_and_volume);
    tcase_add_test(tc, stl_malformed_files_are_format_errors);
    tcase_add_test(tc, clone_copies_shapes);
    suite_add_tcase(s, tc);
    return s;
}
