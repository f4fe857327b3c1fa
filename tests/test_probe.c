/* Suite probe: rigid bodies, joints and the CHOLMOD joint solve (docs/probe.md). Each case
 * compares with mechanics worked out by hand; tolerances are named with their units. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_rng.h>

#include <anchordem/anchordem.h>

#include "probe/probe_internal.h"
#include "common/quat.h"
#include "suites.h"

/* I_w = R diag(d) Rᵀ for the rotation q. */
static void inertia_rotated(ad_quat q, double d0, double d1, double d2, double out[9])
{
    double r[9], d[3] = {d0, d1, d2};
    quat_to_mat(q, r);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = 0;
            for (int k = 0; k < 3; k++)
                s += r[3 * i + k] * d[k] * r[3 * j + k];
            out[3 * i + j] = s;
        }
}

static void mat_vec(const double m[9], ad_vec3 v, ad_vec3 *out)
{
    *out = v3(m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
              m[6] * v.x + m[7] * v.y + m[8] * v.z);
}

static ad_probe *new_probe(void)
{
    ad_probe *p = NULL;
    ck_assert_int_eq(ad_probe_create(&p), AD_OK);
    return p;
}

static int add_body(ad_probe *p, double m, ad_quat frame, double i0, double i1, double i2,
                    ad_vec3 x, ad_quat q)
{
    ad_body_def d = ad_body_def_default();
    d.mass_kg = m;
    inertia_rotated(frame, i0, i1, i2, d.inertia_kg_m2);
    d.position_m = x;
    d.orientation = q;
    int b = -1;
    ck_assert_msg(ad_probe_add_body(p, &d, &b) == AD_OK, "add_body: %s", ad_probe_errmsg(p));
    return b;
}

static int add_joint(ad_probe *p, const ad_joint_def *d)
{
    int j = -1;
    ck_assert_msg(ad_probe_add_joint(p, d, &j) == AD_OK, "add_joint: %s", ad_probe_errmsg(p));
    return j;
}

static ad_body_state state_of(const ad_probe *p, int b)
{
    ad_body_state s;
    ck_assert_int_eq(ad_probe_body_state(p, b, &s), AD_OK);
    return s;
}

/* 1. Free asymmetric body: world angular momentum and energy of the splitting integrator. */
START_TEST(free_body_keeps_angular_momentum)
{
    const double tol_L_rel = 1e-9, tol_E_rel = 1e-6; /* measured: 1.5e-15 and 5.9e-9 */
    const double dt = 1e-3;
    const long n = 100000;
    ad_probe *p = new_probe();
    ad_quat frame = quat_normalize(quat(0.9, 0.3, -0.2, 0.4));
    ad_body_def d = ad_body_def_default();
    d.mass_kg = 2.0;
    inertia_rotated(frame, 1, 2, 3, d.inertia_kg_m2);
    d.orientation = quat_normalize(quat(0.8, -0.1, 0.5, 0.2));
    d.angular_velocity_rad_s = v3(0.7, -1.1, 0.9);
    d.velocity_m_s = v3(0.1, 0.2, -0.3);
    int b = -1;
    ck_assert_int_eq(ad_probe_add_body(p, &d, &b), AD_OK);
    /* body-frame inertia I_b = R0ᵀ I_w R0, to rebuild I_w(t) = R I_b Rᵀ independently */
    double r0[9], ib[9];
    quat_to_mat(d.orientation, r0);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = 0;
            for (int k = 0; k < 3; k++)
                for (int l = 0; l < 3; l++)
                    s += r0[3 * k + i] * d.inertia_kg_m2[3 * k + l] * r0[3 * l + j];
            ib[3 * i + j] = s;
        }
    ad_vec3 L0;
    mat_vec(d.inertia_kg_m2, d.angular_velocity_rad_s, &L0);
    const double E0 = 0.5 * v3_dot(d.angular_velocity_rad_s, L0);
    double max_dL = 0, max_dE = 0;
    for (long k = 0; k < n / 1000; k++) {
        ck_assert_int_eq(ad_probe_step(p, dt, 1000), AD_OK);
        ad_body_state s = state_of(p, b);
        double r[9], iw[9];
        quat_to_mat(s.orientation, r);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                double acc = 0;
                for (int a = 0; a < 3; a++)
                    for (int c = 0; c < 3; c++)
                        acc += r[3 * i + a] * ib[3 * a + c] * r[3 * j + c];
                iw[3 * i + j] = acc;
            }
        ad_vec3 L; /* I_w(t) ω(t): from the reported orientation and angular velocity */
        mat_vec(iw, s.angular_velocity_rad_s, &L);
        max_dL = fmax(max_dL, v3_norm(v3_sub(L, L0)) / v3_norm(L0));
        max_dL = fmax(max_dL, v3_norm(v3_sub(s.angular_momentum_kg_m2_s, L0)) / v3_norm(L0));
        double E = 0.5 * v3_dot(s.angular_velocity_rad_s, L);
        max_dE = fmax(max_dE, fabs(E / E0 - 1));
    }
    fprintf(stderr, "probe free body: max |ΔL|/|L| = %.3g, max |ΔE|/E = %.3g over %ld steps\n",
            max_dL, max_dE, n);
    ck_assert_msg(max_dL < tol_L_rel, "|ΔL|/|L| = %g", max_dL);
    ck_assert_msg(max_dE < tol_E_rel, "|ΔE|/E = %g", max_dE);
    /* the translation is uniform: x = v t */
    ad_body_state s = state_of(p, b);
    ck_assert_close(s.position_m.z, -0.3 * dt * (double)n, 1e-9, "free body z (m)");
    ad_probe_destroy(p);
}
END_TEST

/* 2. Compound pendulum on a spherical joint: T = 2π √(I_pivot / (m g d)). */
START_TEST(pendulum_period)
{
    const double tol_rel = 5e-3;
    const double m = 1.5, dist = 0.5, g = 9.81, th0 = 0.02, dt = 1e-3;
    const double iyy = 0.02;
    ad_probe *p = new_probe();
    ad_quat q0 = quat_axis_angle(v3(0, 1, 0), -th0); /* turns (0,0,−d) to (d sin θ0, 0, …) */
    ad_body_def d = ad_body_def_default();
    d.mass_kg = m;
    inertia_rotated(q0, 0.03, iyy, 0.01, d.inertia_kg_m2);
    d.orientation = q0;
    d.position_m = quat_rotate(q0, v3(0, 0, -dist));
    int b = -1;
    ck_assert_int_eq(ad_probe_add_body(p, &d, &b), AD_OK);
    ad_joint_def j = ad_joint_def_default();
    j.type = AD_JOINT_SPHERICAL;
    j.body_a = b;
    j.body_b = -1;
    j.anchor_m = v3(0, 0, 0);
    add_joint(p, &j);
    ck_assert_int_eq(ad_probe_set_gravity(p, v3(0, 0, -g)), AD_OK);
    const double T = 2 * AD_PI * sqrt((iyy + m * dist * dist) / (m * g * dist));
    double xprev = d.position_m.x, t_first = -1, t_last = -1;
    int crossings = 0;
    const long n = (long)(6.2 * T / dt);
    double max_pivot_err = 0;
    for (long k = 1; k <= n; k++) {
        ck_assert_int_eq(ad_probe_step(p, dt, 1), AD_OK);
        ad_body_state s = state_of(p, b);
        double x = s.position_m.x;
        if (xprev < 0 && x >= 0) { /* upward zero crossing, linear interpolation */
            double tc = dt * ((double)(k - 1) + (-xprev) / (x - xprev));
            if (t_first < 0)
                t_first = tc;
            t_last = tc;
            crossings++;
        }
        xprev = x;
        ad_vec3 pivot = v3_add(s.position_m, quat_rotate(s.orientation, quat_rotate_inv(q0, v3_scale(d.position_m, -1))));
        max_pivot_err = fmax(max_pivot_err, v3_norm(pivot));
    }
    ck_assert_int_ge(crossings, 5);
    double Tm = (t_last - t_first) / (crossings - 1);
    fprintf(stderr, "probe pendulum: T = %.7g s, theory %.7g s (rel. %.3g); pivot drift %.3g m\n",
            Tm, T, Tm / T - 1, max_pivot_err);
    ck_assert_rel(Tm, T, tol_rel, "pendulum period (s)");
    ck_assert_msg(max_pivot_err < 1e-9, "pivot drift %g m", max_pivot_err);
    ad_probe_destroy(p);
}
END_TEST

/* 3. Planar joint under in-plane and out-of-plane loads: z, roll, pitch held. */
START_TEST(planar_joint_holds_plane)
{
    const double tol_z_m = 1e-9, tol_tilt_rad = 1e-9;
    const double dt = 1e-3;
    const long n = 100000;
    ad_probe *p = new_probe();
    ad_quat frame = quat_normalize(quat(0.7, 0.2, 0.5, -0.3));
    ad_body_def d = ad_body_def_default();
    d.mass_kg = 3.0;
    inertia_rotated(frame, 1, 2, 3, d.inertia_kg_m2);
    d.position_m = v3(0.1, 0.2, 0.3);
    d.velocity_m_s = v3(0.1, 0, 0);
    d.angular_velocity_rad_s = v3(0, 0, 0.5);
    int b = -1;
    ck_assert_int_eq(ad_probe_add_body(p, &d, &b), AD_OK);
    ad_joint_def j = ad_joint_def_default();
    j.type = AD_JOINT_PLANAR;
    j.body_a = b;
    j.body_b = -1;
    j.anchor_m = v3(0.15, 0.18, 0.31);
    j.axis = v3(0, 0, 2);
    int jp = add_joint(p, &j);
    ck_assert_int_eq(ad_probe_set_gravity(p, v3(0.01, -0.02, -1.62)), AD_OK);
    const ad_vec3 F = v3(0.03, -0.02, 0.5), tau = v3(0.05, -0.03, 0.02);
    ck_assert_int_eq(ad_probe_set_body_load(p, b, F, tau), AD_OK);
    double max_dz = 0, max_tilt = 0;
    for (long k = 0; k < n / 100; k++) {
        ck_assert_int_eq(ad_probe_step(p, dt, 100), AD_OK);
        ad_body_state s = state_of(p, b);
        max_dz = fmax(max_dz, fabs(s.position_m.z - d.position_m.z));
        ad_vec3 na = quat_rotate(s.orientation, v3(0, 0, 1));
        max_tilt = fmax(max_tilt, hypot(na.x, na.y));
    }
    ad_body_state s = state_of(p, b);
    fprintf(stderr, "probe planar: max |Δz| = %.3g m, max tilt = %.3g rad; yaw rate %.3g rad/s, "
            "x = %.4g m\n", max_dz, max_tilt, s.angular_velocity_rad_s.z, s.position_m.x);
    ck_assert_msg(max_dz < tol_z_m, "z drift %g m", max_dz);
    ck_assert_msg(max_tilt < tol_tilt_rad, "tilt drift %g rad", max_tilt);
    ck_assert_msg(fabs(s.angular_velocity_rad_s.z) > 1.0, "the body spun up (yaw rate %g)",
                  s.angular_velocity_rad_s.z);
    /* the joint carries the out-of-plane load: F_z + m g_z + R_z = 0 (no z acceleration) */
    ad_vec3 rf, rt;
    ck_assert_int_eq(ad_probe_joint_reaction(p, jp, &rf, &rt), AD_OK);
    ck_assert_close(rf.z, -(F.z + 3.0 * -1.62), 1e-3, "planar reaction z (N)");
    ad_probe_destroy(p);
}
END_TEST

/* 4. Compliant joints: static deflection F/k and τ/k_rot. */
START_TEST(compliant_joint_deflection)
{
    const double tol_rel = 1e-2;
    const double dt = 1e-3;
    /* spherical, k = 1e4 N/m, critically damped: c = 2 √(k m) */
    {
        ad_probe *p = new_probe();
        const double m = 1.0, k = 1e4;
        int b = add_body(p, m, quat_identity(), 0.1, 0.1, 0.1, v3(1, 2, 3), quat_identity());
        ad_joint_def j = ad_joint_def_default();
        j.type = AD_JOINT_SPHERICAL;
        j.body_a = b;
        j.anchor_m = v3(1, 2, 3);
        j.stiffness_N_m = k;
        j.damping_N_s_m = 2 * sqrt(k * m);
        add_joint(p, &j);
        const ad_vec3 F = v3(3, -2, 5);
        ck_assert_int_eq(ad_probe_set_body_load(p, b, F, v3(0, 0, 0)), AD_OK);
        ck_assert_int_eq(ad_probe_step(p, dt, 1000), AD_OK);
        ad_vec3 defl = v3_sub(state_of(p, b).position_m, v3(1, 2, 3));
        fprintf(stderr, "probe compliant spherical: |δ| = %.7g m, F/k = %.7g m\n", v3_norm(defl),
                v3_norm(F) / k);
        ck_assert_rel(defl.x, F.x / k, tol_rel, "deflection x (m)");
        ck_assert_rel(defl.y, F.y / k, tol_rel, "deflection y (m)");
        ck_assert_rel(defl.z, F.z / k, tol_rel, "deflection z (m)");
        ad_probe_destroy(p);
    }
    /* fixed, compliant in translation and rotation, rotated inertia */
    {
        ad_probe *p = new_probe();
        const double m = 1.0, k = 2e4, kr = 50, ii = 0.1;
        ad_quat frame = quat_normalize(quat(0.9, 0.1, 0.3, -0.2));
        int b = add_body(p, m, frame, ii, 1.5 * ii, 2 * ii, v3(0, 0, 1), quat_identity());
        ad_joint_def j = ad_joint_def_default();
        j.type = AD_JOINT_FIXED;
        j.body_a = b;
        j.anchor_m = v3(0, 0, 1);
        j.stiffness_N_m = k;
        j.damping_N_s_m = 2 * sqrt(k * m);
        j.rot_stiffness_Nm_rad = kr;
        j.rot_damping_Nm_s_rad = 2 * sqrt(kr * 2 * ii);
        add_joint(p, &j);
        const ad_vec3 F = v3(1, 2, -1), tau = v3(0.02, -0.03, 0.01);
        ck_assert_int_eq(ad_probe_set_body_load(p, b, F, tau), AD_OK);
        ck_assert_int_eq(ad_probe_step(p, dt, 3000), AD_OK);
        ad_body_state s = state_of(p, b);
        ad_vec3 defl = v3_sub(s.position_m, v3(0, 0, 1));
        ad_quat q = s.orientation;
        if (q.w < 0)
            q = quat(-q.w, -q.x, -q.y, -q.z);
        double sv = v3_norm(quat_vec(q)), ang = 2 * atan2(sv, q.w);
        ad_vec3 th = sv > 0 ? v3_scale(quat_vec(q), ang / sv) : v3(0, 0, 0);
        fprintf(stderr, "probe compliant fixed: |δ| = %.7g m (F/k %.7g), |θ| = %.7g rad "
                "(τ/k %.7g)\n", v3_norm(defl), v3_norm(F) / k, v3_norm(th), v3_norm(tau) / kr);
        ck_assert_rel(defl.x, F.x / k, tol_rel, "deflection x (m)");
        ck_assert_rel(defl.y, F.y / k, tol_rel, "deflection y (m)");
        ck_assert_rel(defl.z, F.z / k, tol_rel, "deflection z (m)");
        ck_assert_rel(th.x, tau.x / kr, tol_rel, "rotation x (rad)");
        ck_assert_rel(th.y, tau.y / kr, tol_rel, "rotation y (rad)");
        ck_assert_rel(th.z, tau.z / kr, tol_rel, "rotation z (rad)");
        ad_probe_destroy(p);
    }
}
END_TEST

static ad_quat random_quat(gsl_rng *r)
{
    return quat_normalize(quat(gsl_rng_uniform(r) - 0.5, gsl_rng_uniform(r) - 0.5,
                               gsl_rng_uniform(r) - 0.5, gsl_rng_uniform(r) - 0.5));
}

static ad_vec3 random_vec(gsl_rng *r, double s)
{
    return v3(s * (2 * gsl_rng_uniform(r) - 1), s * (2 * gsl_rng_uniform(r) - 1),
              s * (2 * gsl_rng_uniform(r) - 1));
}

/* 5. The CHOLMOD solve equals a dense GSL Cholesky solve of the same matrix. */
START_TEST(cholmod_matches_dense_solve)
{
    const double tol_rel = 1e-10;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 42);
    ad_probe *p = new_probe();
    for (int k = 0; k < 8; k++) {
        ad_body_def d = ad_body_def_default();
        d.mass_kg = 0.5 + 2 * gsl_rng_uniform(rng);
        inertia_rotated(random_quat(rng), 0.1 + gsl_rng_uniform(rng), 0.1 + gsl_rng_uniform(rng),
                        0.1 + gsl_rng_uniform(rng), d.inertia_kg_m2);
        d.position_m = random_vec(rng, 1);
        d.orientation = random_quat(rng);
        d.velocity_m_s = random_vec(rng, 0.5);
        d.angular_velocity_rad_s = random_vec(rng, 1);
        ck_assert_int_eq(ad_probe_add_body(p, &d, NULL), AD_OK);
    }
    const struct {
        ad_joint_type type;
        int a, b;
        double k, kr, kax;
    } spec[] = {{AD_JOINT_SPHERICAL, 0, -1, 0, 0, 0}, {AD_JOINT_FIXED, 1, 0, 1e3, 50, 0},
                {AD_JOINT_PRISMATIC, 2, 1, 0, 0, 1e2},  {AD_JOINT_SPHERICAL, 3, 2, 0, 0, 0},
                {AD_JOINT_PLANAR, 4, -1, 0, 0, 0},      {AD_JOINT_FIXED, 5, 4, 0, 0, 0},
                {AD_JOINT_PRISMATIC, 6, 5, 0, 0, 0},    {AD_JOINT_SPHERICAL, 7, 3, 2e3, 0, 0},
                {AD_JOINT_SPHERICAL, 7, 6, 0, 0, 0}};
    for (size_t k = 0; k < sizeof spec / sizeof spec[0]; k++) {
        ad_joint_def j = ad_joint_def_default();
        j.type = spec[k].type;
        j.body_a = spec[k].a;
        j.body_b = spec[k].b;
        j.anchor_m = random_vec(rng, 1);
        j.axis = random_vec(rng, 1);
        j.stiffness_N_m = spec[k].k;
        j.damping_N_s_m = spec[k].k > 0 ? 3 : 0;
        j.rot_stiffness_Nm_rad = spec[k].kr;
        j.rot_damping_Nm_s_rad = spec[k].kr > 0 ? 0.5 : 0;
        j.axial_stiffness_N_m = spec[k].kax;
        j.axial_damping_N_s_m = spec[k].kax > 0 ? 1 : 0;
        add_joint(p, &j);
    }
    ck_assert_int_eq(p->n_rows, 3 + 6 + 6 + 3 + 3 + 6 + 5 + 3 + 3);
    ck_assert_int_eq(ad_probe_set_gravity(p, v3(0, 0, -9.81)), AD_OK);
    ck_assert_msg(ad_probe_step(p, 1e-3, 20) == AD_OK, "step: %s", ad_probe_errmsg(p));
    double worst = 0;
    const double dts[] = {1e-4, 1e-3, 1e-2};
    for (int k = 0; k < 3; k++) {
        double rel = 1;
        ck_assert_msg(ad_probe_solve_check(p, dts[k], &rel) == AD_OK, "%s", ad_probe_errmsg(p));
        worst = fmax(worst, rel);
    }
    fprintf(stderr, "probe CHOLMOD vs dense GSL Cholesky: max rel. diff %.3g (%d rows)\n", worst,
            p->n_rows);
    ck_assert_msg(worst < tol_rel, "CHOLMOD vs dense: %g", worst);
    ck_assert_msg(ad_probe_step(p, 1e-3, 20) == AD_OK, "step: %s", ad_probe_errmsg(p));
    ad_probe_destroy(p);
    gsl_rng_free(rng);
}
END_TEST

static void assert_vec_rel(ad_vec3 got, ad_vec3 want, double rel, const char *what)
{
    double err = v3_norm(v3_sub(got, want)), ref = v3_norm(want);
    ck_assert_msg(err <= rel * ref, "%s: got (%.9g, %.9g, %.9g), want (%.9g, %.9g, %.9g); rel. %.3g",
                  what, got.x, got.y, got.z, want.x, want.y, want.z, err / ref);
}

/* 6. Fixed chain statics and a prismatic slide. */
START_TEST(fixed_and_prismatic_chain)
{
    const double tol_rel = 1e-6;
    const double dt = 1e-3;
    ad_probe *p = new_probe();
    ad_quat f0 = quat_normalize(quat(0.9, 0.2, -0.1, 0.3)), f1 = quat_normalize(quat(0.6, -0.4, 0.2, 0.1));
    const ad_vec3 x0 = v3(0, 0, 0), x1 = v3(0.5, 0.1, -0.2), x2 = v3(0, 0, 1), x3 = v3(0.3, 0.2, 1.1);
    int b0 = add_body(p, 2.0, f0, 0.1, 0.2, 0.3, x0, quat_identity());
    int b1 = add_body(p, 1.2, f1, 0.05, 0.08, 0.1, x1, quat_normalize(quat(1, 0.1, 0, 0)));
    int b2 = add_body(p, 0.8, f1, 0.02, 0.03, 0.04, x2, quat_identity());
    const double m3 = 1.7;
    int b3 = add_body(p, m3, f0, 0.01, 0.02, 0.025, x3, quat_normalize(quat(1, 0, 0.2, -0.1)));
    ad_joint_def j = ad_joint_def_default();
    j.type = AD_JOINT_FIXED;
    j.body_a = b0;
    j.body_b = -1;
    j.anchor_m = v3(-0.2, 0.05, 0.1);
    int j0 = add_joint(p, &j);
    j.body_a = b1;
    j.body_b = b0;
    j.anchor_m = v3(0.25, 0.0, -0.1);
    int j1 = add_joint(p, &j);
    j.body_a = b2;
    j.body_b = -1;
    j.anchor_m = x2;
    add_joint(p, &j);
    const ad_vec3 axis = v3(1.0 / 3, 2.0 / 3, 2.0 / 3);
    j.type = AD_JOINT_PRISMATIC;
    j.body_a = b3;
    j.body_b = b2;
    j.anchor_m = v3(0.2, 0.2, 1.0);
    j.axis = v3_scale(axis, 3);
    int j3 = add_joint(p, &j);
    const ad_vec3 F1 = v3(3, -4, 2), T1 = v3(0.3, 0.1, -0.2);
    const ad_vec3 F3 = v3(2, -1, 3), T3 = v3(0.1, -0.2, 0.05);
    ck_assert_int_eq(ad_probe_set_body_load(p, b1, F1, T1), AD_OK);
    ck_assert_int_eq(ad_probe_set_body_load(p, b3, F3, T3), AD_OK);
    const long n = 1000;
    ck_assert_msg(ad_probe_step(p, dt, n) == AD_OK, "%s", ad_probe_errmsg(p));
    ad_vec3 rf, rt;
    /* b1: the joint to b0 takes the load */
    ck_assert_int_eq(ad_probe_joint_reaction(p, j1, &rf, &rt), AD_OK);
    assert_vec_rel(rf, v3_scale(F1, -1), tol_rel, "fixed j1 force (N)");
    assert_vec_rel(rt, v3_scale(T1, -1), tol_rel, "fixed j1 torque (N m)");
    /* b0 + b1 held by the ground joint: moment balance about x0 */
    ck_assert_int_eq(ad_probe_joint_reaction(p, j0, &rf, &rt), AD_OK);
    assert_vec_rel(rf, v3_scale(F1, -1), tol_rel, "fixed j0 force (N)");
    assert_vec_rel(rt, v3_scale(v3_add(T1, v3_cross(v3_sub(x1, x0), F1)), -1), tol_rel,
                   "fixed j0 torque (N m)");
    ck_assert_msg(v3_norm(v3_sub(state_of(p, b1).position_m, x1)) < 1e-12, "b1 moved");
    /* b3 slides along the axis: s = (F·a)/m t²/2, nothing across it */
    const double t = dt * (double)n;
    ad_vec3 dx = v3_sub(state_of(p, b3).position_m, x3);
    double s = v3_dot(dx, axis), s_th = v3_dot(F3, axis) / m3 * t * t / 2;
    double across = v3_norm(v3_sub(dx, v3_scale(axis, s)));
    fprintf(stderr, "probe prismatic: s = %.12g m, theory %.12g m (rel. %.3g), across %.3g m\n",
            s, s_th, s / s_th - 1, across);
    ck_assert_rel(s, s_th, tol_rel, "prismatic slide (m)");
    ck_assert_msg(across < 1e-9, "prismatic: %g m across the axis", across);
    ck_assert_int_eq(ad_probe_joint_reaction(p, j3, &rf, &rt), AD_OK);
    assert_vec_rel(rf, v3_scale(v3_sub(F3, v3_scale(axis, v3_dot(F3, axis))), -1), tol_rel,
                   "prismatic force (N)");
    assert_vec_rel(rt, v3_scale(T3, -1), tol_rel, "prismatic torque (N m)");
    ad_probe_destroy(p);
}
END_TEST

static int ext_clone_int(const void *src, void **dst)
{
    int *c = malloc(sizeof *c);
    if (!c)
        return 1;
    *c = *(const int *)src;
    *dst = c;
    return 0;
}

/* 7. Misuse gives the documented codes; a clone steps bit for bit as the original. */
START_TEST(probe_misuse_and_clone)
{
    ad_probe *p = new_probe();
    ad_body_def d = ad_body_def_default();
    d.mass_kg = 0;
    ck_assert_int_eq(ad_probe_add_body(p, &d, NULL), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_probe_errmsg(p), "mass_kg"));
    d.mass_kg = -1;
    ck_assert_int_eq(ad_probe_add_body(p, &d, NULL), AD_ERR_INVALID);
    d = ad_body_def_default();
    d.inertia_kg_m2[4] = -1;
    ck_assert_int_eq(ad_probe_add_body(p, &d, NULL), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_probe_errmsg(p), "positive definite"));
    d = ad_body_def_default();
    d.inertia_kg_m2[1] = 0.5; /* not symmetric */
    ck_assert_int_eq(ad_probe_add_body(p, &d, NULL), AD_ERR_INVALID);
    d = ad_body_def_default();
    d.inertia_kg_m2[1] = d.inertia_kg_m2[3] = 2; /* symmetric, indefinite */
    ck_assert_int_eq(ad_probe_add_body(p, &d, NULL), AD_ERR_INVALID);
    d = ad_body_def_default();
    d.position_m.x = NAN;
    ck_assert_int_eq(ad_probe_add_body(p, &d, NULL), AD_ERR_INVALID);
    ck_assert_int_eq(ad_probe_body_count(p), 0);

    int b0 = add_body(p, 1, quat_identity(), 1, 2, 3, v3(0, 0, -1), quat_identity());
    int b1 = add_body(p, 2, quat_identity(), 1, 1, 1, v3(0, 0, -2), quat_identity());
    ad_joint_def j = ad_joint_def_default();
    j.body_a = b0;
    j.body_b = b0;
    ck_assert_int_eq(ad_probe_add_joint(p, &j, NULL), AD_ERR_INVALID);
    j.body_b = 7;
    ck_assert_int_eq(ad_probe_add_joint(p, &j, NULL), AD_ERR_INVALID);
    j.body_a = -3;
    j.body_b = -1;
    ck_assert_int_eq(ad_probe_add_joint(p, &j, NULL), AD_ERR_INVALID);
    j = ad_joint_def_default();
    j.type = AD_JOINT_PLANAR;
    j.body_a = b1;
    j.body_b = b0;
    ck_assert_int_eq(ad_probe_add_joint(p, &j, NULL), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_probe_errmsg(p), "body_b"));
    j.body_b = -1;
    j.axis = v3(0, 0, 0);
    ck_assert_int_eq(ad_probe_add_joint(p, &j, NULL), AD_ERR_INVALID);
    j = ad_joint_def_default();
    j.body_a = b0;
    j.stiffness_N_m = -5;
    ck_assert_int_eq(ad_probe_add_joint(p, &j, NULL), AD_ERR_INVALID);
    ck_assert_int_eq(ad_probe_joint_count(p), 0);

    /* a double pendulum with a fixed compliant link */
    j = ad_joint_def_default();
    j.body_a = b0;
    j.anchor_m = v3(0.3, 0, 0);
    add_joint(p, &j);
    j.type = AD_JOINT_FIXED;
    j.body_a = b1;
    j.body_b = b0;
    j.anchor_m = v3(0, 0, -1.5);
    j.rot_stiffness_Nm_rad = 20;
    j.rot_damping_Nm_s_rad = 0.1;
    add_joint(p, &j);
    ck_assert_int_eq(ad_probe_set_gravity(p, v3(0, 0, -9.81)), AD_OK);
    ck_assert_int_eq(ad_probe_step(p, 0, 1), AD_ERR_INVALID);
    ck_assert_int_eq(ad_probe_step(p, -1e-3, 1), AD_ERR_INVALID);
    ck_assert_int_eq(ad_probe_step(p, 1e-3, -1), AD_ERR_INVALID);
    ck_assert_int_eq(ad_probe_body_state(p, 2, &(ad_body_state){0}), AD_ERR_INVALID);
    ck_assert_int_eq(ad_probe_set_body_load(p, -1, v3(0, 0, 0), v3(0, 0, 0)), AD_ERR_INVALID);
    ck_assert_int_eq(ad_probe_step(p, 1e-3, 100), AD_OK);
    d = ad_body_def_default();
    ck_assert_int_eq(ad_probe_add_body(p, &d, NULL), AD_ERR_STATE);
    ck_assert_int_eq(ad_probe_add_joint(p, &j, NULL), AD_ERR_STATE);
    p->attached = 1;
    ck_assert_int_eq(ad_probe_step(p, 1e-3, 1), AD_ERR_STATE);
    p->attached = 0;

    int *tag = malloc(sizeof *tag);
    *tag = 17;
    p->ext = tag;
    p->ext_free = free;
    p->ext_clone = ext_clone_int;
    ad_probe *c = NULL;
    ck_assert_int_eq(ad_probe_clone(p, &c), AD_OK);
    ck_assert_ptr_ne(c->ext, p->ext);
    ck_assert_int_eq(*(int *)c->ext, 17);
    ck_assert_int_eq(ad_probe_step(p, 1e-3, 300), AD_OK);
    ck_assert_int_eq(ad_probe_step(c, 1e-3, 300), AD_OK);
    for (int b = 0; b < 2; b++) {
        ad_body_state sp = state_of(p, b), sc = state_of(c, b);
        ck_assert_msg(memcmp(&sp, &sc, sizeof sp) == 0, "clone body %d differs", b);
    }
    ad_vec3 f1, t1, f2, t2;
    ck_assert_int_eq(ad_probe_joint_reaction(p, 1, &f1, &t1), AD_OK);
    ck_assert_int_eq(ad_probe_joint_reaction(c, 1, &f2, &t2), AD_OK);
    ck_assert(memcmp(&f1, &f2, sizeof f1) == 0 && memcmp(&t1, &t2, sizeof t1) == 0);
    ad_probe_destroy(c);
    ad_probe_destroy(p);
    ad_probe_destroy(NULL);

    /* redundant rigid joints: the joint system is singular; the step fails and leaves the body */
    p = new_probe();
    b0 = add_body(p, 1, quat_identity(), 1, 2, 3, v3(0, 0, 0), quat_identity());
    j = ad_joint_def_default();
    j.type = AD_JOINT_FIXED;
    j.body_a = b0;
    add_joint(p, &j);
    j.type = AD_JOINT_SPHERICAL;
    j.anchor_m = v3(0.5, 0, 0);
    add_joint(p, &j);
    ck_assert_int_eq(ad_probe_set_body_load(p, b0, v3(1, 2, 3), v3(0, 0, 1)), AD_OK);
    ad_status st = ad_probe_step(p, 1e-3, 1);
    fprintf(stderr, "probe redundant joints: %s: %s\n", ad_status_name(st), ad_probe_errmsg(p));
    ck_assert_int_eq(st, AD_ERR_NUMERIC);
    ck_assert_ptr_nonnull(strstr(ad_probe_errmsg(p), "positive definite"));
    ad_body_state s0 = state_of(p, b0);
    ck_assert(s0.position_m.x == 0 && s0.velocity_m_s.x == 0 && s0.angular_momentum_kg_m2_s.z == 0);
    ad_probe_destroy(p);

    /* capacity */
    p = new_probe();
    d = ad_body_def_default();
    for (int k = 0; k < AD_MAX_BODIES; k++)
        ck_assert_int_eq(ad_probe_add_body(p, &d, NULL), AD_OK);
    ck_assert_int_eq(ad_probe_add_body(p, &d, NULL), AD_ERR_CAPACITY);
    ad_probe_destroy(p);
}
END_TEST

Suite *suite_probe(void)
{
    Suite *s = suite_create("probe");
    TCase *tc = tcase_create("multibody");
    tcase_set_timeout(tc, AD_TEST_TIMEOUT_S);
    tcase_add_test(tc, free_body_keeps_angular_momentum);
    tcase_add_test(tc, pendulum_period);
    tcase_add_test(tc, planar_joint_holds_plane);
    tcase_add_test(tc, compliant_joint_deflection);
    tcase_add_test(tc, cholmod_matches_dense_solve);
    tcase_add_test(tc, fixed_and_prismatic_chain);
    tcase_add_test(tc, probe_misuse_and_clone);
    suite_add_tcase(s, tc);
    return s;
}
