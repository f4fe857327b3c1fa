/* Rigid bodies of the probe: set-up from a def and the leapfrog integrator.
 *
 * State: centre of mass x, orientation q (body → world), the velocity v and the world
 * angular momentum L of the last half step (leapfrog: kicks change v and L, drifts move x
 * and q). In the world frame dL/dt = τ has no gyroscopic term, so a kick is L += τ h. The
 * drift turns the body as the free rigid body does with that L, by the symmetric splitting
 * of H = Σ Π_i²/(2 I_i) into its three principal-axis parts, each solved exactly (a rotation
 * about one principal axis at a constant rate): R1(h/2) R2(h/2) R3(h) R2(h/2) R1(h/2)
 * (Dullweber, Leimkuhler & McLachlan 1997; Reich 1994). Every part keeps the world L, so a
 * free body keeps L to round-off, and the map is symplectic, so the energy error stays
 * bounded (O(h²)) instead of drifting. docs/probe.md §2. */
#include <math.h>
#include <string.h>

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_vector.h>

#include "probe/probe_internal.h"
#include "common/quat.h"

static void mat_vec(const double m[9], const double v[3], double out[3])
{
    for (int r = 0; r < 3; r++)
        out[r] = m[3 * r] * v[0] + m[3 * r + 1] * v[1] + m[3 * r + 2] * v[2];
}

ad_status ad_rbody_init(ad_rbody *b, const ad_body_def *def, ad_errbuf *err)
{
    if (!(def->mass_kg > 0) || !isfinite(def->mass_kg))
        return ad_fail(err, AD_ERR_INVALID, "probe: body mass_kg = %g; must be finite and > 0",
                       def->mass_kg);
    const ad_quat q0 = def->orientation;
    if (!quat_isfinite(q0) || !(quat_norm(q0) > 1e-12))
        return ad_fail(err, AD_ERR_INVALID,
                       "probe: body orientation = (%g, %g, %g, %g); must be a finite non-zero "
                       "quaternion", q0.w, q0.x, q0.y, q0.z);
    if (!v3_isfinite(def->position_m) || !v3_isfinite(def->velocity_m_s) ||
        !v3_isfinite(def->angular_velocity_rad_s))
        return ad_fail(err, AD_ERR_INVALID,
                       "probe: body position_m, velocity_m_s, angular_velocity_rad_s must be "
                       "finite");
    const double *iw = def->inertia_kg_m2;
    double scale = 0;
    for (int k = 0; k < 9; k++) {
        if (!isfinite(iw[k]))
            return ad_fail(err, AD_ERR_INVALID, "probe: body inertia_kg_m2[%d] = %g; must be finite",
                           k, iw[k]);
        scale = fmax(scale, fabs(iw[k]));
    }
    for (int r = 0; r < 3; r++)
        for (int c = r + 1; c < 3; c++)
            if (fabs(iw[3 * r + c] - iw[3 * c + r]) > 1e-12 * scale)
                return ad_fail(err, AD_ERR_INVALID,
                               "probe: body inertia_kg_m2[%d] = %g and [%d] = %g; the tensor "
                               "must be symmetric", 3 * r + c, iw[3 * r + c], 3 * c + r,
                               iw[3 * c + r]);
    if (!(scale > 0))
        return ad_fail(err, AD_ERR_INVALID,
                       "probe: body inertia_kg_m2 is zero; must be symmetric positive definite");

    memset(b, 0, sizeof *b);
    b->mass = def->mass_kg;
    b->inv_mass = 1.0 / def->mass_kg;
    b->x = def->position_m;
    b->q = quat_normalize(q0);
    b->v = def->velocity_m_s;

    /* inertia in the body frame: I_b = Rᵀ I_w R; then its principal axes (GSL symmv) */
    double r[9], ib[9];
    quat_to_mat(b->q, r);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = 0;
            for (int k = 0; k < 3; k++)
                for (int l = 0; l < 3; l++)
                    s += r[3 * k + i] * iw[3 * k + l] * r[3 * l + j];
            ib[3 * i + j] = s;
        }
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++)
            ib[3 * i + j] = ib[3 * j + i] = 0.5 * (ib[3 * i + j] + ib[3 * j + i]);
    gsl_matrix_view mv = gsl_matrix_view_array(ib, 3, 3);
    double eval_d[3], evec_d[9];
    gsl_vector_view ev = gsl_vector_view_array(eval_d, 3);
    gsl_matrix_view evm = gsl_matrix_view_array(evec_d, 3, 3);
    gsl_eigen_symmv_workspace *ws = gsl_eigen_symmv_alloc(3);
    if (!ws)
        return ad_fail(err, AD_ERR_NOMEM, "probe: no memory for the inertia eigen-solve");
    int gst = gsl_eigen_symmv(&mv.matrix, &ev.vector, &evm.matrix, ws);
    gsl_eigen_symmv_free(ws);
    if (gst)
        return ad_fail(err, AD_ERR_NUMERIC, "probe: GSL eigen-solve of the inertia failed (%d)", gst);
    gsl_eigen_symmv_sort(&ev.vector, &evm.matrix, GSL_EIGEN_SORT_VAL_ASC);
    if (!(eval_d[0] > 1e-14 * eval_d[2]))
        return ad_fail(err, AD_ERR_INVALID,
                       "probe: body inertia_kg_m2 has eigenvalues %g, %g, %g kg m²; must be "
                       "symmetric positive definite (all > 0)", eval_d[0], eval_d[1], eval_d[2]);
    for (int i = 0; i < 3; i++) {
        b->inertia_p[i] = eval_d[i];
        b->axis_p[i] = v3_unit(v3(evec_d[i], evec_d[3 + i], evec_d[6 + i]));
    }
    /* right-handed principal frame: a0 × a1 = a2 */
    b->axis_p[2] = v3_unit(v3_cross(b->axis_p[0], b->axis_p[1]));
    b->axis_p[1] = v3_unit(v3_cross(b->axis_p[2], b->axis_p[0]));

    /* L = I_w ω (world) */
    double w[3] = {def->angular_velocity_rad_s.x, def->angular_velocity_rad_s.y,
                   def->angular_velocity_rad_s.z}, l[3];
    mat_vec(iw, w, l);
    b->L = v3(l[0], l[1], l[2]);
    return AD_OK;
}

void ad_rbody_inv_inertia(const ad_rbody *b, double inv_i[9])
{
    memset(inv_i, 0, 9 * sizeof inv_i[0]);
    for (int k = 0; k < 3; k++) {
        ad_vec3 a = quat_rotate(b->q, b->axis_p[k]);
        double c[3] = {a.x, a.y, a.z}, s = 1.0 / b->inertia_p[k];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                inv_i[3 * i + j] += s * c[i] * c[j];
    }
}

ad_vec3 ad_rbody_omega(const ad_rbody *b)
{
    /* ω = Σ_k a_k (a_k · L)/I_k over the world principal axes a_k */
    ad_vec3 w = v3(0, 0, 0);
    for (int k = 0; k < 3; k++) {
        ad_vec3 a = quat_rotate(b->q, b->axis_p[k]);
        w = v3_add(w, v3_scale(a, v3_dot(a, b->L) / b->inertia_p[k]));
    }
    return w;
}

double ad_rbody_kinetic_energy(const ad_rbody *b)
{
    double e = 0.5 * b->mass * v3_norm2(b->v);
    for (int k = 0; k < 3; k++) {
        double pk = v3_dot(quat_rotate(b->q, b->axis_p[k]), b->L);
        e += 0.5 * pk * pk / b->inertia_p[k];
    }
    return e;
}

/* Exact flow of H_k = Π_k²/(2 I_k) over tau: the body turns about its principal axis k by
 * φ = τ Π_k / I_k; the body-frame components of the (fixed) world L turn by −φ. */
static void sub_rotation(ad_rbody *b, double pi[3], int k, double tau)
{
    double phi = tau * pi[k] / b->inertia_p[k];
    b->q = quat_mul(b->q, quat_axis_angle(b->axis_p[k], phi));
    int i = (k + 1) % 3, j = (k + 2) % 3;
    double c = cos(phi), s = sin(phi);
    double pi_i = c * pi[i] + s * pi[j];
    double pi_j = -s * pi[i] + c * pi[j];
    pi[i] = pi_i;
    pi[j] = pi_j;
}

void ad_rbody_drift(ad_rbody *b, double h)
{
    b->x = v3_add(b->x, v3_scale(b->v, h));
    double pi[3];
    for (int k = 0; k < 3; k++)
        pi[k] = v3_dot(quat_rotate(b->q, b->axis_p[k]), b->L);
    sub_rotation(b, pi, 0, 0.5 * h);
    sub_rotation(b, pi, 1, 0.5 * h);
    sub_rotation(b, pi, 2, h);
    sub_rotation(b, pi, 1, 0.5 * h);
    sub_rotation(b, pi, 0, 0.5 * h);
    b->q = quat_normalize(b->q);
}
