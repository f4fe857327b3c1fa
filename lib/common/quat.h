/* Internal: unit-quaternion helpers on ad_quat (w + xi + yj + zk, a rotation local → world).
 * Hamilton convention: q ⊗ p applies p first, then q; a vector turns as v' = q v q*. */
#ifndef AD_PROBE_QUAT_H
#define AD_PROBE_QUAT_H

#include <math.h>

#include "anchordem/types.h"
#include "common/vec3.h"

static inline ad_quat quat(double w, double x, double y, double z) { return (ad_quat){w, x, y, z}; }
static inline ad_quat quat_identity(void) { return quat(1, 0, 0, 0); }
static inline ad_quat quat_conj(ad_quat q) { return quat(q.w, -q.x, -q.y, -q.z); }
static inline ad_vec3 quat_vec(ad_quat q) { return v3(q.x, q.y, q.z); }

/* a ⊗ b */
static inline ad_quat quat_mul(ad_quat a, ad_quat b)
{
    return quat(a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
                a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w);
}

static inline double quat_norm(ad_quat q) { return sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z); }

/* q/|q|; the identity for a zero quaternion. */
static inline ad_quat quat_normalize(ad_quat q)
{
    double n = quat_norm(q);
    if (!(n > 0))
        return quat_identity();
    return quat(q.w / n, q.x / n, q.y / n, q.z / n);
}

/* q v q* for a unit q: v + 2w (u × v) + 2 u × (u × v), u = vec(q). */
static inline ad_vec3 quat_rotate(ad_quat q, ad_vec3 v)
{
    ad_vec3 u = quat_vec(q);
    ad_vec3 t = v3_scale(v3_cross(u, v), 2.0);
    return v3_add(v3_add(v, v3_scale(t, q.w)), v3_cross(u, t));
}

/* q* v q: world → local. */
static inline ad_vec3 quat_rotate_inv(ad_quat q, ad_vec3 v) { return quat_rotate(quat_conj(q), v); }

/* Rotation by angle about a unit axis. */
static inline ad_quat quat_axis_angle(ad_vec3 unit_axis, double angle_rad)
{
    double s = sin(0.5 * angle_rad);
    return quat(cos(0.5 * angle_rad), unit_axis.x * s, unit_axis.y * s, unit_axis.z * s);
}

/* Rotation by the rotation vector θ (axis θ/|θ|, angle |θ|). */
static inline ad_quat quat_from_rotvec(ad_vec3 theta)
{
    double a = v3_norm(theta);
    if (a < 1e-300)
        return quat_identity();
    return quat_axis_angle(v3_scale(theta, 1.0 / a), a);
}

/* Rotation angle of a unit quaternion (rad, in [0, π]). */
static inline double quat_angle(ad_quat q)
{
    return 2.0 * atan2(sqrt(q.x * q.x + q.y * q.y + q.z * q.z), fabs(q.w));
}

/* Row-major rotation matrix of a unit quaternion. */
static inline void quat_to_mat(ad_quat q, double r[9])
{
    double w = q.w, x = q.x, y = q.y, z = q.z;
    r[0] = 1 - 2 * (y * y + z * z);
    r[1] = 2 * (x * y - w * z);
    r[2] = 2 * (x * z + w * y);
    r[3] = 2 * (x * y + w * z);
    r[4] = 1 - 2 * (x * x + z * z);
    r[5] = 2 * (y * z - w * x);
    r[6] = 2 * (x * z - w * y);
    r[7] = 2 * (y * z + w * x);
    r[8] = 1 - 2 * (x * x + y * y);
}

/* Unit quaternion of a proper rotation matrix (row-major), Shepperd's method. */
static inline ad_quat quat_from_mat(const double r[9])
{
    double tr = r[0] + r[4] + r[8];
    ad_quat q;
    if (tr > 0) {
        double s = 2.0 * sqrt(tr + 1.0);
        q = quat(0.25 * s, (r[7] - r[5]) / s, (r[2] - r[6]) / s, (r[3] - r[1]) / s);
    } else if (r[0] > r[4] && r[0] > r[8]) {
        double s = 2.0 * sqrt(1.0 + r[0] - r[4] - r[8]);
        q = quat((r[7] - r[5]) / s, 0.25 * s, (r[1] + r[3]) / s, (r[2] + r[6]) / s);
    } else if (r[4] > r[8]) {
        double s = 2.0 * sqrt(1.0 + r[4] - r[0] - r[8]);
        q = quat((r[2] - r[6]) / s, (r[1] + r[3]) / s, 0.25 * s, (r[5] + r[7]) / s);
    } else {
        double s = 2.0 * sqrt(1.0 + r[8] - r[0] - r[4]);
        q = quat((r[3] - r[1]) / s, (r[2] + r[6]) / s, (r[5] + r[7]) / s, 0.25 * s);
    }
    return quat_normalize(q);
}

static inline int quat_isfinite(ad_quat q)
{
    return isfinite(q.w) && isfinite(q.x) && isfinite(q.y) && isfinite(q.z);
}

#endif
