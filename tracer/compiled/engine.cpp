// The compiled engine: whitted's wavefront (tracer/wavefront.py) for one batch of primary rays, in C++.
//
// It computes what wavefront.radiance computes, with the same IEEE operations in the same order, so the
// images are the same bytes. Every function below names the NumPy function it follows; the orders that
// NumPy itself chooses (its einsum and reductions) are checked against the running NumPy when the engine
// is loaded (tracer/compiled/__init__.py, self_check), and the engine refuses to run where they differ.
//
// Build flags (setup.py): -O3 -ffp-contract=off, no fast-math: no fused multiply-add, no reassociation.
//
// Rays of one generation are processed one after another, in the wavefront's order, and spawn the next
// generation in its order (reflected rays first, then refracted ones, each by parent), so each sample's
// radiance is summed in the order of NumPy's bincounts: per generation, the escaped rays' background in
// float64, then the hits' light in float64, each sum cast to the working precision and added.
// Callers run batches (tiles) on several threads: the engine keeps no state between calls.

#include <Python.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <new>
#include <vector>

namespace {

using i64 = int64_t;
using i32 = int32_t;

// ----------------------------------------------------------------------------------------------------
// The scene, as tracer/compiled/__init__.py packs it (class SceneDesc there: the same fields, in order).
// Float arrays are in the working precision, C order; ids are global primitive ids (registry order).

struct SceneDesc {
    i64 is_float32;
    i64 n_spheres, sphere_first;
    const void *sphere_center, *sphere_radius;  // (P, 3), (P,)
    const i32 *sphere_material;
    i64 n_planes, plane_first;
    const void *plane_center, *plane_normal, *plane_dual_u, *plane_dual_v;  // (P, 3)
    const void *plane_offset, *plane_center_u, *plane_center_v;  // (P,)
    const i32 *plane_material;
    i64 n_triangles, triangle_first;
    const void *tri_vertices, *tri_normal, *tri_dual1, *tri_dual2;  // (P, 3, 3), (P, 3) x 3
    const void *tri_corner_normals;  // (P, 3, 3) or null
    const uint8_t *tri_smooth;  // (P,) or null
    const i32 *tri_material;
    i64 n_materials;
    const void *diffuse, *ka, *kd, *ks, *exponent, *kr, *kt, *ior;  // (M, 3), (M,) ...
    const i32 *fresnel;
    i64 n_lights;
    const i32 *light_kind;  // 0 point, 1 distant (whitted.core.ir.LIGHT_KINDS)
    const void *light_position, *light_direction, *light_color;  // (L, 3)
    const void *ambient, *background;  // (3,)
    i64 max_depth;
    double min_weight;
    i64 ray_budget, transmissive, any_reflection, any_refraction;
    i64 n_nodes;  // 0: no BVH, every primitive is tested
    const void *node_lo, *node_hi;  // (M, 3)
    const i64 *node_first, *node_count;
    const int8_t *node_axis;
    const i64 *bvh_primitives;
    double shadow_keep;  // 1 - SHADOW_END[dtype] (tracer/lights/point.py)
    double gamma2, gamma3, gamma5, gamma7;  // pbrt's gamma(k) in the working precision (tracer/shapes/triangles.py)
    double pad_eps;  // PAD_ULPS * eps (tracer/bvh.py, ray_pads)
    const void *window_origin, *window_u, *window_v, *camera_eye, *camera_forward;  // (3,) each (RenderScene)
    i64 orthographic, width, height;
    // Ellipsoids and CSG operands: unit spheres under world-to-object maps (tracer/shapes/ellipsoid.py).
    i64 n_ellipsoids, ellipsoid_first;
    const void *ell_linear, *ell_translation, *ell_error;  // (P, 3, 3), (P, 3), (P,): point_error_bound per primitive
    const i32 *ell_material;
    i64 n_csg, csg_first, n_leaves;
    const void *leaf_linear, *leaf_translation, *leaf_error;  // (L, 3, 3), (L, 3), (L,)
    const i32 *leaf_material;
    const i32 *csg_node_op, *csg_node_left, *csg_node_right, *csg_node_leaf, *csg_first_node, *csg_root;
    const void *dgesv, *sgesv;  // NumPy's LAPACK gesv (np.linalg.solve calls dgesv, in float64 for float32 too), or null
};

// LAPACK's gesv with 64-bit integers, as NumPy's bundled OpenBLAS exports it.
using dgesv_t = void (*)(const i64 *n, const i64 *nrhs, double *a, const i64 *lda, i64 *ipiv, double *b, const i64 *ldb, i64 *info);

// What one call returns besides the radiance: the counts RenderStats keeps, and why it stopped.
struct TraceOut {
    i64 primary, reflected, refracted, shadow, total_internal;
    i64 status;  // 0 done, 1 the ray budget was exceeded, 2 out of memory
    i64 budget_traced, budget_depth;  // with status 1: the rays traced and the depth, for the message
};

constexpr int LIGHT_POINT = 0;
constexpr int FRESNEL_SCHLICK = 1, FRESNEL_DIELECTRIC = 2;

template <class T> constexpr T inf() { return std::numeric_limits<T>::infinity(); }

// ----------------------------------------------------------------------------------------------------
// NumPy's elementwise functions, as NumPy computes them.

// np.minimum / np.maximum: NaN if either is NaN.
template <class T> inline T np_minimum(T a, T b) { return (std::isnan(a) || std::isnan(b)) ? (std::isnan(a) ? a : b) : (a < b ? a : b); }
template <class T> inline T np_maximum(T a, T b) { return (std::isnan(a) || std::isnan(b)) ? (std::isnan(a) ? a : b) : (a > b ? a : b); }
// np.fmax / np.fmin: the other one where one is NaN.
template <class T> inline T np_fmax(T a, T b) { return std::isnan(a) ? b : (std::isnan(b) ? a : (a > b ? a : b)); }
template <class T> inline T np_fmin(T a, T b) { return std::isnan(a) ? b : (std::isnan(b) ? a : (a < b ? a : b)); }
// np.clip(x, lo, hi): NaN stays.
template <class T> inline T np_clip(T x, T lo, T hi) {
    T t = std::isnan(x) ? x : (x > lo ? x : lo);
    return std::isnan(t) ? t : (t < hi ? t : hi);
}
inline double np_power(double x, double y) { return std::pow(x, y); }  // np.power (x ** y): libm's pow
inline float np_power(float x, float y) { return ::powf(x, y); }
inline double np_sqrt(double x) { return std::sqrt(x); }
inline float np_sqrt(float x) { return ::sqrtf(x); }

// dot3 (tracer/shapes/base.py): the components summed x, y, z.
template <class T> inline T dot3(const T *a, const T *b) { return (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]; }
// np.einsum("nk,nk->n") (optics.dot and the einsums of the shapes): NumPy 2's sum of products in 128-bit
// lanes; for float64 that is (x + z) + y, for float32 x + y + z (self_check holds this to the running NumPy).
inline double dot_einsum(const double *a, const double *b) { return (a[0] * b[0] + a[2] * b[2]) + a[1] * b[1]; }
inline float dot_einsum(const float *a, const float *b) { return (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]; }
// np.linalg.norm(v, axis=1): sqrt of the squares summed x, y, z.
template <class T> inline T norm3(const T *v) { return np_sqrt((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2]); }

// ----------------------------------------------------------------------------------------------------
// The scene in typed form.

template <class T> struct Scene {
    const SceneDesc &s;
    const T *sc, *sr;  // spheres
    const T *pc, *pn, *pu, *pv, *poff, *pcu, *pcv;  // planes
    const T *tv, *tn, *td1, *td2, *tcn;  // triangles
    const T *diffuse, *ka, *kd, *ks, *exponent, *kr, *kt, *ior;
    const T *lpos, *ldir, *lcol, *ambient, *background;
    const T *lo, *hi;
    const T *el, *et, *ee, *ll, *lt, *le;  // ellipsoids and CSG leaves: linear, translation, error
    T min_weight, shadow_keep, g2, g3, g5, g7, pad_eps;
    explicit Scene(const SceneDesc &d)
        : s(d), sc((const T *)d.sphere_center), sr((const T *)d.sphere_radius), pc((const T *)d.plane_center),
          pn((const T *)d.plane_normal), pu((const T *)d.plane_dual_u), pv((const T *)d.plane_dual_v),
          poff((const T *)d.plane_offset), pcu((const T *)d.plane_center_u), pcv((const T *)d.plane_center_v),
          tv((const T *)d.tri_vertices), tn((const T *)d.tri_normal), td1((const T *)d.tri_dual1), td2((const T *)d.tri_dual2),
          tcn((const T *)d.tri_corner_normals), diffuse((const T *)d.diffuse), ka((const T *)d.ka), kd((const T *)d.kd),
          ks((const T *)d.ks), exponent((const T *)d.exponent), kr((const T *)d.kr), kt((const T *)d.kt), ior((const T *)d.ior),
          lpos((const T *)d.light_position), ldir((const T *)d.light_direction), lcol((const T *)d.light_color),
          ambient((const T *)d.ambient), background((const T *)d.background), lo((const T *)d.node_lo), hi((const T *)d.node_hi),
          el((const T *)d.ell_linear), et((const T *)d.ell_translation), ee((const T *)d.ell_error),
          ll((const T *)d.leaf_linear), lt((const T *)d.leaf_translation), le((const T *)d.leaf_error),
          min_weight((T)d.min_weight), shadow_keep((T)d.shadow_keep), g2((T)d.gamma2), g3((T)d.gamma3), g5((T)d.gamma5),
          g7((T)d.gamma7), pad_eps((T)d.pad_eps) {}
    i64 total() const { return s.n_spheres + s.n_ellipsoids + s.n_planes + s.n_csg + s.n_triangles; }
    bool is_sphere(i64 id) const { return id >= s.sphere_first && id < s.sphere_first + s.n_spheres; }
    bool is_ellipsoid(i64 id) const { return id >= s.ellipsoid_first && id < s.ellipsoid_first + s.n_ellipsoids; }
    bool is_plane(i64 id) const { return id >= s.plane_first && id < s.plane_first + s.n_planes; }
    bool is_csg(i64 id) const { return id >= s.csg_first && id < s.csg_first + s.n_csg; }
};

// The surface a ray starts on (tracer/shapes/base.py, Leaving): a global id, -1 for none.
struct Leaving { i64 primitive; bool inward; };

// ----------------------------------------------------------------------------------------------------
// Spheres (tracer/shapes/sphere.py: sphere_roots, quadratic_roots; base.py: without_start, first_positive).

template <class T> inline void sphere_roots(const Scene<T> &S, i64 k, const T *o, const T *d, T &near, T &far) {
    const T *c = S.sc + 3 * k;
    T oc[3] = {o[0] - c[0], o[1] - c[1], o[2] - c[2]};
    T b = dot3(oc, d);
    T f[3] = {oc[0] - b * d[0], oc[1] - b * d[1], oc[2] - b * d[2]};
    T r = S.sr[k];
    T r2 = r * r;
    T disc = r2 - dot3(f, f);
    T cc = dot3(oc, oc) - r2;
    bool miss = disc < 0;
    T root = np_sqrt(miss ? T(0) : disc);
    T q = -(b + std::copysign(root, b));
    T t_a = q / T(1);
    T t_b = (q == 0) ? t_a : cc / q;
    near = np_minimum(t_a, t_b);
    far = np_maximum(t_a, t_b);
    if (miss) near = far = inf<T>();
}

template <class T> inline void without_start(i64 id, const Leaving &leaving, T &near, T &far) {
    if (leaving.primitive == id) {
        near = -inf<T>();
        if (!leaving.inward) far = -inf<T>();
    }
}

template <class T> inline T first_positive(T near, T far) { return near > 0 ? near : (far > 0 ? far : inf<T>()); }

template <class T> inline int chord_crossings(T near, T far, T limit) {
    return int(near > 0 && near < limit) + int(far > 0 && far < limit);
}

// ----------------------------------------------------------------------------------------------------
// Bounded planes (tracer/shapes/plane.py: plane_roots, without_start_plane).

template <class T> inline T plane_root(const Scene<T> &S, i64 k, const T *o, const T *d) {
    const T *n = S.pn + 3 * k;
    T denom = dot3(d, n);
    T numer = S.poff[k] - dot3(o, n);
    bool parallel = denom == 0;
    T t = numer / (parallel ? T(1) : denom);
    T point[3] = {o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]};
    T a = dot3(point, S.pu + 3 * k) - S.pcu[k];
    T b = dot3(point, S.pv + 3 * k) - S.pcv[k];
    bool inside = (std::fabs(a) <= 1) && (std::fabs(b) <= 1) && !parallel;
    return inside ? t : inf<T>();
}

// ----------------------------------------------------------------------------------------------------
// Triangles (tracer/shapes/triangles.py: dominant_axis, watertight_t, pairs_t).

template <class T> inline int dominant_axis(const T *d) {
    T x = std::fabs(d[0]), y = std::fabs(d[1]), z = std::fabs(d[2]);
    return x > y ? (x > z ? 0 : 2) : (y > z ? 1 : 2);
}

template <class T> inline T edge(T ax, T ay, T bx, T by) { return ax * by - ay * bx; }

template <class T> inline T watertight_t(const Scene<T> &S, i64 k, const T *o, const T *d, int kz) {
    int kx = kz == 2 ? 0 : kz + 1;
    int ky = kx == 2 ? 0 : kx + 1;
    T dz = d[kz];
    T shear_x = -d[kx] / dz, shear_y = -d[ky] / dz, shear_z = T(1) / dz;
    T x[3], y[3], z[3];
    const T *v = S.tv + 9 * k;
    for (int c = 0; c < 3; ++c) {
        const T *corner = v + 3 * c;
        T pz = corner[kz] - o[kz];
        x[c] = (corner[kx] - o[kx]) + shear_x * pz;
        y[c] = (corner[ky] - o[ky]) + shear_y * pz;
        z[c] = pz;
    }
    T e0 = edge(x[1], y[1], x[2], y[2]), e1 = edge(x[2], y[2], x[0], y[0]), e2 = edge(x[0], y[0], x[1], y[1]);
    if (sizeof(T) == 4 && (e0 == 0 || e1 == 0 || e2 == 0)) {  // pbrt's fallback: exact float64 products
        e0 = (T)edge<double>(x[1], y[1], x[2], y[2]);
        e1 = (T)edge<double>(x[2], y[2], x[0], y[0]);
        e2 = (T)edge<double>(x[0], y[0], x[1], y[1]);
    }
    bool inside = !((e0 < 0 || e1 < 0 || e2 < 0) && (e0 > 0 || e1 > 0 || e2 > 0));
    if (!inside) return inf<T>();
    T z0 = z[0] * shear_z, z1 = z[1] * shear_z, z2 = z[2] * shear_z;
    T det = (e0 + e1) + e2;
    T t_scaled = (e0 * z0 + e1 * z1) + e2 * z2;
    bool miss = (det == 0) || (det < 0 && t_scaled >= 0) || (det > 0 && t_scaled <= 0);
    T inverse = T(1) / (det == 0 ? T(1) : det);
    T t = t_scaled * inverse;
    T max_z = np_maximum(np_maximum(std::fabs(z0), std::fabs(z1)), std::fabs(z2));
    T max_x = np_maximum(np_maximum(std::fabs(x[0]), std::fabs(x[1])), std::fabs(x[2]));
    T max_y = np_maximum(np_maximum(std::fabs(y[0]), std::fabs(y[1])), std::fabs(y[2]));
    T delta_z = S.g3 * max_z;
    T delta_x = S.g5 * (max_x + max_z);
    T delta_y = S.g5 * (max_y + max_z);
    T delta_e = T(2) * ((S.g2 * max_x * max_y + delta_y * max_x) + delta_x * max_y);
    T max_e = np_maximum(np_maximum(std::fabs(e0), std::fabs(e1)), std::fabs(e2));
    T delta_t = T(3) * ((S.g3 * max_e * max_z + delta_e * max_z) + delta_z * max_e) * std::fabs(inverse);
    miss = miss || !(t > delta_t);
    return miss ? inf<T>() : t;
}

// ----------------------------------------------------------------------------------------------------
// Ellipsoids (tracer/shapes/ellipsoid.py: unit_sphere_roots, geometry) and CSG solids (tracer/csg.py).

// quadratic_roots for a general a (tracer/shapes/sphere.py).
template <class T> inline void quadratic_roots(T a, T b, T c, T disc, T &near, T &far) {
    bool miss = disc < 0;
    T root = np_sqrt(miss ? T(0) : disc);
    T q = -(b + std::copysign(root, b));
    T t_a = q / a;
    T t_b = (q == 0) ? t_a : c / q;
    near = np_minimum(t_a, t_b);
    far = np_maximum(t_a, t_b);
    if (miss) near = far = inf<T>();
}

// unit_sphere_roots: the ray in the object space of world-to-object map (linear, translation), by components.
template <class T> inline void unit_sphere_roots(const T *linear, const T *translation, const T *o, const T *d, T &near, T &far) {
    T o_obj[3], d_obj[3];
    for (int i = 0; i < 3; ++i) {
        o_obj[i] = dot3(linear + 3 * i, o) + translation[i];
        d_obj[i] = dot3(linear + 3 * i, d);
    }
    T a = dot3(d_obj, d_obj);
    T b = dot3(o_obj, d_obj);
    T c = dot3(o_obj, o_obj) - T(1);
    T ratio = b / a;
    T f[3] = {o_obj[0] - ratio * d_obj[0], o_obj[1] - ratio * d_obj[1], o_obj[2] - ratio * d_obj[2]};
    T disc = a * (T(1) - dot3(f, f));
    quadratic_roots(a, b, c, disc, near, far);
}

inline void gesv(const SceneDesc &s, double *a, double *b) {
    i64 n = 3, nrhs = 1, lda = 3, ldb = 3, ipiv[3], info = 0;
    ((dgesv_t)s.dgesv)(&n, &nrhs, a, &lda, ipiv, b, &ldb, &info);
}
// np.linalg.solve computes in float64 whatever the input (linalg._commonType) and rounds the result.
inline void gesv(const SceneDesc &s, float *a, float *b) {
    double wide_a[9], wide_b[3];
    for (int i = 0; i < 9; ++i) wide_a[i] = a[i];
    for (int i = 0; i < 3; ++i) wide_b[i] = b[i];
    gesv(s, wide_a, wide_b);
    for (int i = 0; i < 3; ++i) b[i] = (float)wide_b[i];
}

// ellipsoid.geometry: the point projected onto the unit sphere's image and the unit outward normal.
// The point goes back to world space through np.linalg.solve, i.e. LAPACK's gesv on the map in column order.
template <class T> inline void ellipsoid_geometry(const SceneDesc &s, const T *linear, const T *translation, T *point, T *normal) {
    T q[3];
    for (int i = 0; i < 3; ++i) q[i] = dot_einsum(linear + 3 * i, point) + translation[i];  // einsum("nij,nj->ni")
    T length = norm3(q);
    for (int i = 0; i < 3; ++i) q[i] = q[i] / length;
    T a[9], b[3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) a[i + 3 * j] = linear[3 * i + j];
    for (int i = 0; i < 3; ++i) b[i] = q[i] - translation[i];
    gesv(s, a, b);
    for (int i = 0; i < 3; ++i) point[i] = b[i];
    for (int i = 0; i < 3; ++i) normal[i] = (linear[i] * q[0] + linear[3 + i] * q[1]) + linear[6 + i] * q[2];  // einsum("nji,nj->ni")
    T n_length = norm3(normal);
    for (int i = 0; i < 3; ++i) normal[i] = normal[i] / n_length;
}

// One boundary of a span list: where the ray enters (a span's start) or leaves (its end) a node's set.
template <class T> struct Boundary { T t; i64 leaf; bool flip; };

template <class T> struct Spans {
    std::vector<Boundary<T>> start, end;  // span i is [start[i].t, end[i].t)
};

template <class T> inline bool sort_before(T a, T b) { return a < b || (std::isnan(b) && !std::isnan(a)); }  // NaN last

// csg.combine for one ray: the spans of a op b, from the sorted boundaries where the Boolean changes.
template <class T> void combine(int op, const Spans<T> &a, const Spans<T> &b, Spans<T> &out, std::vector<Boundary<T>> &all) {
    bool flip_b = op == 3;  // CSG_DIFFERENCE: b's surfaces face into it
    all.clear();
    for (auto &x : a.start) all.push_back(x);
    for (auto &x : a.end) all.push_back(x);
    for (auto x : b.start) { x.flip = x.flip != flip_b; all.push_back(x); }
    for (auto x : b.end) { x.flip = x.flip != flip_b; all.push_back(x); }
    for (size_t i = 1; i < all.size(); ++i)  // stable, as np.argsort(kind="stable")
        for (size_t j = i; j > 0 && sort_before(all[j].t, all[j - 1].t); --j) std::swap(all[j], all[j - 1]);
    auto inside = [](const Spans<T> &spans, T t) {
        for (size_t i = 0; i < spans.start.size(); ++i)
            if (spans.start[i].t <= t && t < spans.end[i].t) return true;
        return false;
    };
    out.start.clear();
    out.end.clear();
    bool before = false;
    for (auto &boundary : all) {
        bool in_a = inside(a, boundary.t), in_b = inside(b, boundary.t);
        bool after = op == 1 ? (in_a || in_b) : op == 2 ? (in_a && in_b) : (in_a && !in_b);
        if (after && !before) out.start.push_back(boundary);
        if (before && !after) out.end.push_back(boundary);
        before = after;
    }
    // A span opened and never closed (only at t = inf) has no end; the NumPy arrays pad it with inf.
    while (out.end.size() < out.start.size()) out.end.push_back({inf<T>(), -1, false});
}

// csg.solid_spans: the spans of every node of solid k, bottom-up; the root's are left in spans[root].
template <class T> struct CsgWork {
    std::vector<Spans<T>> spans;
    std::vector<Boundary<T>> all;
};

template <class T> const Spans<T> &solid_spans(const Scene<T> &S, i64 k, const T *o, const T *d, CsgWork<T> &work) {
    const SceneDesc &s = S.s;
    i64 first = s.csg_first_node[k], root = s.csg_root[k];
    if ((i64)work.spans.size() < root - first + 1) work.spans.resize(root - first + 1);
    for (i64 node = first; node <= root; ++node) {
        Spans<T> &out = work.spans[node - first];
        int op = s.csg_node_op[node];
        if (op == 0) {
            i64 leaf = s.csg_node_leaf[node];
            T near, far;
            unit_sphere_roots(S.ll + 9 * leaf, S.lt + 3 * leaf, o, d, near, far);
            out.start.assign(1, {near, leaf, false});
            out.end.assign(1, {far, leaf, false});
        } else {
            combine(op, work.spans[s.csg_node_left[node] - first], work.spans[s.csg_node_right[node] - first], out, work.all);
        }
    }
    return work.spans[root - first];
}

// csg.first_boundary: the nearest boundary with t > 0 (starts before ends at equal t).
template <class T> inline T first_boundary(const Spans<T> &spans, i64 &leaf, bool &flip) {
    T best = inf<T>();
    leaf = -1;
    flip = false;
    bool found = false;
    for (const auto *list : {&spans.start, &spans.end})
        for (const auto &b : *list) {
            T t = b.t > 0 ? b.t : inf<T>();
            if (!found || t < best) {
                best = t;
                leaf = b.leaf;
                flip = b.flip;
                found = true;
            }
        }
    return best;
}

// ----------------------------------------------------------------------------------------------------
// One ray against the scene: nearest hit, and the crossings of a shadow segment.

// The nearest hit of the ray on global primitive id, t = inf for none (each kind's nearest / nearest_pairs);
// for a CSG solid also the operand hit and whether its normal is reversed.
template <class T> inline T primitive_t(const Scene<T> &S, i64 id, const T *o, const T *d, int kz, const Leaving &leaving, i64 &leaf,
                                        bool &flip, CsgWork<T> &work) {
    const SceneDesc &s = S.s;
    if (S.is_sphere(id)) {
        T near, far;
        sphere_roots(S, id - s.sphere_first, o, d, near, far);
        without_start(id, leaving, near, far);
        return first_positive(near, far);
    }
    if (S.is_ellipsoid(id)) {
        i64 k = id - s.ellipsoid_first;
        T near, far;
        unit_sphere_roots(S.el + 9 * k, S.et + 3 * k, o, d, near, far);
        without_start(id, leaving, near, far);
        return first_positive(near, far);
    }
    if (S.is_csg(id))  // not convex: its rays start off the surface instead of skipping it
        return first_boundary(solid_spans(S, id - s.csg_first, o, d, work), leaf, flip);
    if (S.is_plane(id)) {
        T t = plane_root(S, id - s.plane_first, o, d);
        if (leaving.primitive == id) t = -inf<T>();
        return t > 0 ? t : inf<T>();
    }
    T t = watertight_t(S, id - s.triangle_first, o, d, kz);
    return leaving.primitive == id ? inf<T>() : t;
}

struct Crossing { i64 id; i32 material; int count; };

// How many surfaces of global primitive id the segment 0 < t < t_max crosses, and their material; a CSG
// solid's span boundaries (starts, then ends: csg.boundaries_within) go to found one by one.
template <class T> inline int primitive_crossings(const Scene<T> &S, i64 id, const T *o, const T *d, int kz, T t_max,
                                                  const Leaving &leaving, i32 &material, CsgWork<T> &work,
                                                  std::vector<Crossing> &found) {
    const SceneDesc &s = S.s;
    if (S.is_sphere(id)) {
        T near, far;
        sphere_roots(S, id - s.sphere_first, o, d, near, far);
        without_start(id, leaving, near, far);
        material = s.sphere_material[id - s.sphere_first];
        return chord_crossings(near, far, t_max);
    }
    if (S.is_ellipsoid(id)) {
        i64 k = id - s.ellipsoid_first;
        T near, far;
        unit_sphere_roots(S.el + 9 * k, S.et + 3 * k, o, d, near, far);
        without_start(id, leaving, near, far);
        material = s.ell_material[k];
        return chord_crossings(near, far, t_max);
    }
    if (S.is_csg(id)) {
        const Spans<T> &spans = solid_spans(S, id - s.csg_first, o, d, work);
        int crossed = 0;
        for (const auto *list : {&spans.start, &spans.end})
            for (const auto &b : *list)
                if (b.t > 0 && b.t < t_max) {
                    found.push_back({id, s.leaf_material[b.leaf], 1});
                    ++crossed;
                }
        material = -1;  // the crossings are in found already
        return crossed;
    }
    if (S.is_plane(id)) {
        T t = plane_root(S, id - s.plane_first, o, d);
        if (leaving.primitive == id) t = -inf<T>();
        material = s.plane_material[id - s.plane_first];
        return int(t > 0 && t < t_max);
    }
    T t = watertight_t(S, id - s.triangle_first, o, d, kz);
    if (leaving.primitive == id) t = inf<T>();
    material = s.tri_material[id - s.triangle_first];
    return int(t < t_max);
}

// The ray's slab test of a BVH node (tracer/bvh.py, slab_entries): whether the pair is kept.
// A NaN (0 * inf: an origin on a slab's plane, parallel to it) needs a zero direction component; rays
// without one take the first branch, where NaN cannot arise and min, max, fmin and fmax are plain.
template <class T> inline bool node_kept(const Scene<T> &S, i64 node, const T *o, const T *inverse, T pad, T limit, bool plain) {
    const T *lo = S.lo + 3 * node, *hi = S.hi + 3 * node;
    if (plain) {
        T a0 = ((lo[0] - pad) - o[0]) * inverse[0], b0 = ((hi[0] + pad) - o[0]) * inverse[0];
        T a1 = ((lo[1] - pad) - o[1]) * inverse[1], b1 = ((hi[1] + pad) - o[1]) * inverse[1];
        T a2 = ((lo[2] - pad) - o[2]) * inverse[2], b2 = ((hi[2] + pad) - o[2]) * inverse[2];
        T n0 = a0 < b0 ? a0 : b0, n1 = a1 < b1 ? a1 : b1, n2 = a2 < b2 ? a2 : b2;
        T f0 = a0 > b0 ? a0 : b0, f1 = a1 > b1 ? a1 : b1, f2 = a2 > b2 ? a2 : b2;
        T enter = n0 > n1 ? n0 : n1;
        enter = enter > n2 ? enter : n2;
        T exit_ = f0 < f1 ? f0 : f1;
        exit_ = exit_ < f2 ? exit_ : f2;
        return !((enter > exit_) || (exit_ < 0) || (enter > limit));
    }
    T near[3], far[3];
    for (int c = 0; c < 3; ++c) {
        T t0 = ((lo[c] - pad) - o[c]) * inverse[c];
        T t1 = ((hi[c] + pad) - o[c]) * inverse[c];
        near[c] = np_minimum(t0, t1);
        far[c] = np_maximum(t0, t1);
    }
    T enter = np_fmax(np_fmax(near[0], near[1]), near[2]);
    T exit_ = np_fmin(np_fmin(far[0], far[1]), far[2]);
    return !((enter > exit_) || (exit_ < 0) || (enter > limit));  // NaN keeps the pair
}

template <class T> struct Walk {
    T inverse[3];
    T pad;
    bool negative[3];
    bool plain;  // no zero direction component and a finite origin: no NaN in the slab tests
    i64 stack[128];
    Walk(const Scene<T> &S, const T *o, const T *d) {
        T m = 0;  // np.abs(origins).max(axis=1, initial=0)
        plain = true;
        for (int c = 0; c < 3; ++c) {
            inverse[c] = T(1) / d[c];
            negative[c] = d[c] < 0;
            m = np_maximum(m, std::fabs(o[c]));
            plain = plain && d[c] != 0 && std::isfinite(inverse[c]) && std::isfinite(o[c]);
        }
        pad = m * S.pad_eps;
        plain = plain && std::isfinite(pad);
    }
};

// Nearest hit over the scene (intersect.nearest_hits): the smallest t, ties to the lower global id.
template <class T> inline void nearest(const Scene<T> &S, const T *o, const T *d, const Leaving &leaving, T &best_t, i64 &best,
                                        i64 &best_leaf, bool &best_flip, CsgWork<T> &work) {
    best_t = inf<T>();
    best = -1;
    best_leaf = -1;
    best_flip = false;
    int kz = S.s.n_triangles ? dominant_axis(d) : 2;
    auto consider = [&](i64 id) {
        i64 leaf = -1;
        bool flip = false;
        T t = primitive_t(S, id, o, d, kz, leaving, leaf, flip, work);
        if (t < best_t || (t == best_t && id < best)) {
            best_t = t;
            best = id;
            best_leaf = leaf;
            best_flip = flip;
        }
    };
    if (!S.s.n_nodes) {
        for (i64 id = 0, n = S.total(); id < n; ++id) consider(id);
        return;
    }
    Walk<T> w(S, o, d);
    int top = 0;
    w.stack[top++] = 0;
    while (top) {
        i64 node = w.stack[--top];
        if (!node_kept(S, node, o, w.inverse, w.pad, best_t, w.plain)) continue;
        i64 count = S.s.node_count[node], first = S.s.node_first[node];
        if (count > 0) {
            for (i64 j = 0; j < count; ++j) consider(S.s.bvh_primitives[first + j]);
        } else {
            int second = w.negative[S.s.node_axis[node]] ? 1 : 0;  // going down the split axis, the second child is nearer
            w.stack[top++] = first + (1 - second);
            w.stack[top++] = first + second;
        }
    }
}

// The light passing the segment 0 < t < t_max (shading.transmittance): the opaque rule's 0 or 1, or the
// transmissive rule's product of kt ** count, per kind in registry order, each kind's factors in id order.
template <class T> inline T transmittance(const Scene<T> &S, const T *o, const T *d, T t_max, const Leaving &leaving,
                                          std::vector<Crossing> &found, CsgWork<T> &work) {
    int kz = S.s.n_triangles ? dominant_axis(d) : 2;
    bool opaque = !S.s.transmissive;
    found.clear();
    bool blocked = false;
    auto consider = [&](i64 id) {
        i32 material;
        int count = primitive_crossings(S, id, o, d, kz, t_max, leaving, material, work, found);
        if (count) {
            if (opaque) blocked = true;
            else if (material >= 0) found.push_back({id, material, count});
        }
    };
    if (!S.s.n_nodes) {
        for (i64 id = 0, n = S.total(); id < n && !blocked; ++id) consider(id);
    } else {
        Walk<T> w(S, o, d);
        int top = 0;
        w.stack[top++] = 0;
        while (top && !blocked) {
            i64 node = w.stack[--top];
            if (!node_kept(S, node, o, w.inverse, w.pad, t_max, w.plain)) continue;
            i64 count = S.s.node_count[node], first = S.s.node_first[node];
            if (count > 0) {
                for (i64 j = 0; j < count && !blocked; ++j) consider(S.s.bvh_primitives[first + j]);
            } else {
                int second = w.negative[S.s.node_axis[node]] ? 1 : 0;
                w.stack[top++] = first + (1 - second);
                w.stack[top++] = first + second;
            }
        }
        // Factors multiply in id order (the brute force's column order, as intersect.packed_crossings sorts them;
        // the sort is stable, so a CSG solid's boundaries keep their order).
        for (size_t a = 1; a < found.size(); ++a)
            for (size_t b = a; b > 0 && found[b - 1].id > found[b].id; --b) std::swap(found[b - 1], found[b]);
    }
    if (opaque) return blocked ? T(0) : T(1);
    T passed = 1;
    size_t i = 0;
    const SceneDesc &s = S.s;
    i64 kind_first[5] = {s.sphere_first, s.ellipsoid_first, s.plane_first, s.csg_first, s.triangle_first};
    i64 kind_end[5] = {s.sphere_first + s.n_spheres, s.ellipsoid_first + s.n_ellipsoids, s.plane_first + s.n_planes,
                       s.csg_first + s.n_csg, s.triangle_first + s.n_triangles};
    for (int kind = 0; kind < 5; ++kind) {  // kinds in id order (the registry's)
        bool any = false;
        T product = 1;
        for (; i < found.size() && found[i].id >= kind_first[kind] && found[i].id < kind_end[kind]; ++i) {
            T factor = np_power(S.kt[found[i].material], T(found[i].count));
            product = any ? product * factor : factor;
            any = true;
        }
        if (any) passed = passed * product;
    }
    return passed;
}

// ----------------------------------------------------------------------------------------------------
// Surfaces (each kind's surface, point_error and material; intersect.surface_geometry).

template <class T> struct Barycentric { T w[3]; };

template <class T> inline Barycentric<T> barycentrics(const Scene<T> &S, i64 k, const T *p) {
    const T *v0 = S.tv + 9 * k;
    T local[3] = {p[0] - v0[0], p[1] - v0[1], p[2] - v0[2]};
    T b1 = np_clip(dot_einsum(local, S.td1 + 3 * k), T(0), T(1));
    T b2 = np_clip(dot_einsum(local, S.td2 + 3 * k), T(0), T(1) - b1);
    return {{(T(1) - b1) - b2, b1, b2}};
}

template <class T> inline void shading_normal(const Scene<T> &S, i64 k, const Barycentric<T> &b, T *out) {
    const T *geometric = S.tn + 3 * k;
    if (!S.tcn) {
        for (int c = 0; c < 3; ++c) out[c] = geometric[c];
        return;
    }
    const T *cn = S.tcn + 9 * k;
    T smooth[3];
    for (int c = 0; c < 3; ++c) smooth[c] = (b.w[0] * cn[c] + b.w[1] * cn[3 + c]) + b.w[2] * cn[6 + c];
    if (dot_einsum(smooth, geometric) < 0)
        for (int c = 0; c < 3; ++c) smooth[c] = -smooth[c];
    T length = norm3(smooth);
    bool usable = length > T(1e-6) && S.s.tri_smooth[k];
    for (int c = 0; c < 3; ++c) out[c] = usable ? smooth[c] / length : geometric[c];
}

// The hit point projected onto the surface, its unit outward normal, its error bound and material.
template <class T> inline void surface(const Scene<T> &S, i64 id, i64 leaf, bool flip, T *point, T *normal, T &error, i32 &material) {
    const SceneDesc &s = S.s;
    error = 0;
    if (S.is_ellipsoid(id)) {
        i64 k = id - s.ellipsoid_first;
        ellipsoid_geometry(s, S.el + 9 * k, S.et + 3 * k, point, normal);
        material = s.ell_material[k];  // convex: rays skip it, error 0
    } else if (S.is_csg(id)) {  // the operand's surface; reversed for subtracted operands
        ellipsoid_geometry(s, S.ll + 9 * leaf, S.lt + 3 * leaf, point, normal);
        if (flip)
            for (int i = 0; i < 3; ++i) normal[i] = -normal[i];
        error = S.le[leaf];
        material = s.leaf_material[leaf];
    } else if (S.is_sphere(id)) {
        i64 k = id - s.sphere_first;
        const T *c = S.sc + 3 * k;
        T radial[3] = {point[0] - c[0], point[1] - c[1], point[2] - c[2]};
        T length = norm3(radial);
        for (int i = 0; i < 3; ++i) normal[i] = radial[i] / length;
        for (int i = 0; i < 3; ++i) point[i] = c[i] + S.sr[k] * normal[i];
        material = s.sphere_material[k];
    } else if (S.is_plane(id)) {
        i64 k = id - s.plane_first;
        const T *n = S.pn + 3 * k, *c = S.pc + 3 * k;
        T local[3] = {point[0] - c[0], point[1] - c[1], point[2] - c[2]};
        T height = dot_einsum(local, n);
        for (int i = 0; i < 3; ++i) point[i] = point[i] - height * n[i];
        for (int i = 0; i < 3; ++i) normal[i] = n[i];
        material = s.plane_material[k];
    } else {
        i64 k = id - s.triangle_first;
        Barycentric<T> b = barycentrics(S, k, point);
        const T *v = S.tv + 9 * k;
        T on[3];
        for (int i = 0; i < 3; ++i) on[i] = (b.w[0] * v[i] + b.w[1] * v[3 + i]) + b.w[2] * v[6 + i];
        shading_normal(S, k, b, normal);
        // point_error (Triangles.point_error, called with the projected point): pbrt's bound from the
        // barycentric sum of the corners, over the cosine of the shading and the geometric normal.
        Barycentric<T> be = barycentrics(S, k, on);
        T spread[3];
        for (int i = 0; i < 3; ++i)
            spread[i] = S.g7 * ((std::fabs(be.w[0] * v[i]) + std::fabs(be.w[1] * v[3 + i])) + std::fabs(be.w[2] * v[6 + i]));
        const T *geometric = S.tn + 3 * k;
        T absolute[3] = {std::fabs(geometric[0]), std::fabs(geometric[1]), std::fabs(geometric[2])};
        T along = dot_einsum(absolute, spread);
        T shading[3];
        shading_normal(S, k, be, shading);
        T cosine = std::fabs(dot_einsum(shading, geometric));
        error = along / np_maximum(cosine, T(1e-2));
        for (int i = 0; i < 3; ++i) point[i] = on[i];
        material = s.tri_material[k];
    }
}

// ----------------------------------------------------------------------------------------------------
// Media stacks (tracer/media.py): the materials a ray is inside, innermost last.

// A few entries inline (rays are seldom inside more than a few solids), more on the heap.
struct Stack {
    static constexpr int INLINE = 6;
    i32 count = 0;
    i32 inline_entries[INLINE];
    std::vector<i32> more;  // entries past INLINE
    i32 at(int i) const { return i < INLINE ? inline_entries[i] : more[i - INLINE]; }
    void push(i32 material) {
        if (count < INLINE) inline_entries[count] = material;
        else more.push_back(material);
        ++count;
    }
    i32 innermost() const { return count ? at(count - 1) : -1; }
    Stack left(i32 material) const {  // without the innermost entry equal to material
        int found = -1;
        for (int i = count; i-- > 0;)
            if (at(i) == material) {
                found = i;
                break;
            }
        if (found < 0) return *this;
        Stack out;
        for (int i = 0; i < count; ++i)
            if (i != found) out.push(at(i));
        return out;
    }
    Stack entered(i32 material) const {
        Stack out = *this;
        out.push(material);
        return out;
    }
};

// ----------------------------------------------------------------------------------------------------
// The wavefront.

template <class T> struct Generation {
    std::vector<T> o, d, w;  // (n, 3)
    std::vector<i64> sample, leaving;
    std::vector<uint8_t> inward;
    std::vector<Stack> media;
    size_t size() const { return sample.size(); }
    void reserve(size_t n) {
        o.reserve(3 * n); d.reserve(3 * n); w.reserve(3 * n);
        sample.reserve(n); leaving.reserve(n); inward.reserve(n); media.reserve(n);
    }
    void add(const T *origin, const T *direction, const T *weight, i64 s, i64 from, bool in, Stack &&stack) {
        for (int c = 0; c < 3; ++c) {
            o.push_back(origin[c]);
            d.push_back(direction[c]);
            w.push_back(weight[c]);
        }
        sample.push_back(s);
        leaving.push_back(from);
        inward.push_back(in);
        media.push_back(std::move(stack));
    }
};

// What leaves one hit besides shadow rays (wavefront.secondary_weights and _seamless).
template <class T> struct Secondary {
    T w_r, w_t;
    T reflected[3], refracted[3];
    bool total_internal;
};

template <class T> void trace(const SceneDesc &desc, i64 n, const T *origins, const T *directions, T *radiance, TraceOut &out) {
    Scene<T> S(desc);
    const SceneDesc &s = desc;
    std::fill(radiance, radiance + 3 * n, T(0));
    std::vector<double> sum_missed(3 * n, 0.0), sum_hit(3 * n, 0.0);
    std::vector<i64> touched_missed, touched_hit;
    std::vector<Crossing> found;
    CsgWork<T> work;
    Generation<T> rays;
    rays.reserve(n);
    T one[3] = {1, 1, 1};
    for (i64 i = 0; i < n; ++i) rays.add(origins + 3 * i, directions + 3 * i, one, i, -1, false, Stack());
    out.primary += n;
    i64 traced = n;
    bool spawning = s.any_reflection || s.any_refraction;
    for (i64 depth = 1; depth <= s.max_depth; ++depth) {
        size_t count = rays.size();
        bool last = depth == s.max_depth || !spawning;
        std::vector<Secondary<T>> secondary;
        std::vector<size_t> hit_rows;
        std::vector<T> points, facings, outwards, errors;
        std::vector<i32> materials;
        std::vector<i64> hit_ids;
        std::vector<uint8_t> enterings;
        if (!last) {
            secondary.reserve(count);
            hit_rows.reserve(count);
            points.reserve(3 * count); facings.reserve(3 * count); outwards.reserve(3 * count);
            errors.reserve(count); materials.reserve(count); hit_ids.reserve(count); enterings.reserve(count);
        }
        touched_missed.clear();
        touched_hit.clear();
        for (size_t r = 0; r < count; ++r) {
            const T *o = &rays.o[3 * r], *d = &rays.d[3 * r], *w = &rays.w[3 * r];
            i64 sample = rays.sample[r];
            T t;
            i64 id, leaf;
            bool flip;
            nearest(S, o, d, Leaving{rays.leaving[r], rays.inward[r] != 0}, t, id, leaf, flip, work);
            if (id < 0) {  // escaped: weight * background, summed in float64 as np.bincount does
                if (sum_missed[3 * sample] == 0.0 && sum_missed[3 * sample + 1] == 0.0 && sum_missed[3 * sample + 2] == 0.0)
                    touched_missed.push_back(sample);
                for (int c = 0; c < 3; ++c) sum_missed[3 * sample + c] += (double)(w[c] * S.background[c]);
                continue;
            }
            T point[3] = {o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]};
            T outward[3], error;
            i32 material;
            surface(S, id, leaf, flip, point, outward, error, material);
            T cos_outward = dot_einsum(d, outward);
            bool entering = cos_outward <= 0;
            T facing[3];
            for (int c = 0; c < 3; ++c) facing[c] = entering ? outward[c] : -outward[c];
            // Media (media.interface): the indices on either side, and whether there is a surface at all.
            T n1 = 0, n2 = 0;
            bool through = false;
            const Stack &stack = rays.media[r];
            if (s.any_refraction) {
                i32 outside = stack.innermost();
                i32 after_exit = stack.left(material).innermost();
                T own = S.ior[material];
                auto medium_index = [&](i32 row) { return row >= 0 ? S.ior[row] : T(1); };
                n1 = entering ? medium_index(outside) : own;
                n2 = entering ? own : medium_index(after_exit);
                through = entering ? outside == material : after_exit == material;
            }
            // Local illumination with shadow rays (shading.local_illumination).
            const T *od = S.diffuse + 3 * material;
            T local[3];
            for (int c = 0; c < 3; ++c) local[c] = through ? T(0) : (S.ka[material] * S.ambient[c]) * od[c];
            T view[3] = {-d[0], -d[1], -d[2]};
            for (i64 l = 0; l < s.n_lights && !through; ++l) {
                T direction[3], distance;
                if (s.light_kind[l] == LIGHT_POINT) {
                    const T *position = S.lpos + 3 * l;
                    T to_light[3] = {position[0] - point[0], position[1] - point[1], position[2] - point[2]};
                    distance = norm3(to_light);
                    T divisor = distance == 0 ? T(1) : distance;
                    for (int c = 0; c < 3; ++c) direction[c] = to_light[c] / divisor;
                } else {
                    for (int c = 0; c < 3; ++c) direction[c] = S.ldir[3 * l + c];
                    distance = inf<T>();
                }
                T nl = dot_einsum(facing, direction);
                if (!(nl > 0)) continue;
                T start[3];
                for (int c = 0; c < 3; ++c) start[c] = point[c] + (T(2) * error) * facing[c];
                T t_max;
                if (s.light_kind[l] == LIGHT_POINT) {
                    const T *position = S.lpos + 3 * l;
                    T to_light[3] = {position[0] - start[0], position[1] - start[1], position[2] - start[2]};
                    t_max = norm3(to_light) * S.shadow_keep;
                } else {
                    t_max = distance;
                }
                ++out.shadow;
                T shadow = transmittance(S, start, direction, t_max, Leaving{id, !entering}, found, work);
                T mirrored[3];
                for (int c = 0; c < 3; ++c) mirrored[c] = (T(2) * nl) * facing[c] - direction[c];
                T r_dot_v = np_maximum(dot_einsum(mirrored, view), T(0));
                // ks * r_dot_v ** n; where ks is 0 the product is +0 for any finite power (r_dot_v <= 1 + rounding).
                T highlight = (S.ks[material] == 0 && !std::isnan(r_dot_v)) ? T(0) : S.ks[material] * np_power(r_dot_v, S.exponent[material]);
                const T *arriving = S.lcol + 3 * l;
                for (int c = 0; c < 3; ++c) {
                    T contribution = (S.kd[material] * od[c]) * nl + highlight;
                    local[c] += (shadow * arriving[c]) * contribution;
                }
            }
            if (sum_hit[3 * sample] == 0.0 && sum_hit[3 * sample + 1] == 0.0 && sum_hit[3 * sample + 2] == 0.0)
                touched_hit.push_back(sample);
            for (int c = 0; c < 3; ++c) sum_hit[3 * sample + c] += (double)(w[c] * local[c]);
            if (last) continue;
            // Secondary weights (wavefront.secondary_weights, optics.reflect, refract, schlick, dielectric).
            Secondary<T> sec;
            T kr = S.kr[material], kt = S.kt[material];
            T dn = dot_einsum(d, facing);
            for (int c = 0; c < 3; ++c) sec.reflected[c] = d[c] - (T(2) * dn) * facing[c];
            sec.total_internal = false;
            if (!s.any_refraction) {
                sec.w_r = kr;
                sec.w_t = 0;
                for (int c = 0; c < 3; ++c) sec.refracted[c] = 0;
            } else {
                T eta = n1 / n2;
                T cos_i = np_clip(-dn, T(0), T(1));
                T k = T(1) - (eta * eta) * (T(1) - cos_i * cos_i);
                bool total = k < 0;
                T cos_t = np_sqrt(total ? T(0) : k);
                T refracted[3];
                for (int c = 0; c < 3; ++c) refracted[c] = eta * d[c] + (eta * cos_i - cos_t) * facing[c];
                T length = norm3(refracted);
                T divisor = length == 0 ? T(1) : length;
                for (int c = 0; c < 3; ++c) sec.refracted[c] = total ? T(0) : refracted[c] / divisor;
                T fresnel = 0;
                int mode = s.fresnel[material];
                if (mode == FRESNEL_SCHLICK) {
                    T r0 = (n1 - n2) / (n1 + n2);
                    r0 = r0 * r0;
                    T cosine = n1 <= n2 ? cos_i : cos_t;
                    fresnel = n1 == n2 ? T(0) : r0 + (T(1) - r0) * np_power(T(1) - cosine, T(5));
                } else if (mode == FRESNEL_DIELECTRIC) {
                    T s_den = n1 * cos_i + n2 * cos_t;
                    T p_den = n2 * cos_i + n1 * cos_t;
                    bool grazing = s_den == 0 || p_den == 0;
                    T r_s = (n1 * cos_i - n2 * cos_t) / (grazing ? T(1) : s_den);
                    T r_p = (n2 * cos_i - n1 * cos_t) / (grazing ? T(1) : p_den);
                    fresnel = n1 == n2 ? T(0) : (grazing ? T(1) : (r_s * r_s + r_p * r_p) / T(2));
                }
                if (total) fresnel = 1;
                sec.w_r = kr + kt * fresnel;
                sec.w_t = kt * (T(1) - fresnel);
                sec.total_internal = total && kt > 0;
                if (through) {  // no surface: the ray goes on unbent at weight 1 (wavefront._seamless)
                    sec.w_r = 0;
                    sec.w_t = 1;
                    for (int c = 0; c < 3; ++c) sec.refracted[c] = d[c];
                    sec.total_internal = false;
                }
            }
            out.total_internal += sec.total_internal;
            secondary.push_back(sec);
            hit_rows.push_back(r);
            for (int c = 0; c < 3; ++c) {
                points.push_back(point[c]);
                facings.push_back(facing[c]);
                outwards.push_back(outward[c]);
            }
            errors.push_back(error);
            materials.push_back(material);
            hit_ids.push_back(id);
            enterings.push_back(entering);
        }
        // The generation's sums, cast to the working precision and added: the escaped rays', then the hits'.
        for (i64 sample : touched_missed) {
            for (int c = 0; c < 3; ++c) {
                radiance[3 * sample + c] += (T)sum_missed[3 * sample + c];
                sum_missed[3 * sample + c] = 0.0;
            }
        }
        for (i64 sample : touched_hit) {
            for (int c = 0; c < 3; ++c) {
                radiance[3 * sample + c] += (T)sum_hit[3 * sample + c];
                sum_hit[3 * sample + c] = 0.0;
            }
        }
        if (last || hit_rows.empty()) break;
        // Spawn: the reflected rays of every hit in order, then the refracted ones (wavefront.radiance).
        Generation<T> next;
        next.reserve(2 * hit_rows.size());
        for (int kind = 0; kind < 2; ++kind) {
            T side = kind == 0 ? T(1) : T(-1);
            for (size_t h = 0; h < hit_rows.size(); ++h) {
                const Secondary<T> &sec = secondary[h];
                T coefficient = kind == 0 ? sec.w_r : sec.w_t;
                if (!(coefficient > 0)) continue;
                size_t r = hit_rows[h];
                const T *w = &rays.w[3 * r];
                T weight[3] = {w[0] * coefficient, w[1] * coefficient, w[2] * coefficient};
                T largest = np_maximum(np_maximum(weight[0], weight[1]), weight[2]);
                if (!(largest >= S.min_weight)) continue;
                const T *direction = kind == 0 ? sec.reflected : sec.refracted;
                const T *point = &points[3 * h], *facing = &facings[3 * h];
                T origin[3];
                T offset = (T(2) * side) * errors[h];
                for (int c = 0; c < 3; ++c) origin[c] = point[c] + offset * facing[c];
                bool inward = dot_einsum(direction, &outwards[3 * h]) < 0;
                Stack stack = kind == 0 ? rays.media[r]
                                        : (enterings[h] ? rays.media[r].entered(materials[h]) : rays.media[r].left(materials[h]));
                next.add(origin, direction, weight, rays.sample[r], hit_ids[h], inward, std::move(stack));
                if (kind == 0) ++out.reflected; else ++out.refracted;
            }
        }
        if (!next.size()) break;
        traced += (i64)next.size();
        if (s.ray_budget && traced > s.ray_budget * n) {
            out.status = 1;
            out.budget_traced = traced;
            out.budget_depth = depth + 1;
            return;
        }
        rays = std::move(next);
    }
}

// ----------------------------------------------------------------------------------------------------
// The BVH build (tracer/bvh.py, build_bvh): the same tree, node for node, a level at a time as NumPy
// builds it (the bins of a node depend on the largest node of its size class in the level), in float64.

constexpr int BINS = 12, MAX_LEAF = 4;
constexpr double TRAVERSAL_COST = 0.5;

inline double surface_area(const double *lo, const double *hi) {
    double size[3];
    for (int c = 0; c < 3; ++c) size[c] = np_maximum(hi[c] - lo[c], 0.0);
    return 2 * ((size[0] * size[1] + size[1] * size[2]) + size[2] * size[0]);
}

struct Open { i64 id, start, count; };

struct BuildOut { i64 used, depth; };

// Boxes lo, hi (p, 3) float64; writes node_lo, node_hi (2p - 1, 3), first, count, axis (2p - 1), order (p).
void build_bvh(i64 p, const double *box_lo, const double *box_hi, double *node_lo, double *node_hi, i64 *first, i64 *count,
               int8_t *split_axis, i64 *order, BuildOut &out) {
    std::vector<double> centroid(3 * p);
    for (i64 i = 0; i < 3 * p; ++i) centroid[i] = (box_lo[i] + box_hi[i]) / 2;
    for (i64 i = 0; i < p; ++i) order[i] = i;
    std::vector<Open> open = {{0, 0, p}};
    std::vector<i64> members, placed;
    std::vector<int> bins;  // (member, axis)
    std::vector<i64> bin_count;
    std::vector<double> bin_lo, bin_hi, left_lo, left_hi, right_lo, right_hi;
    i64 used = 1, depth = 0;
    while (!open.empty()) {
        ++depth;
        i64 largest_in_class[4] = {0, 0, 0, 0};  // bvh.SIZE_CLASSES: nodes of (1, 2], (2, 4], (4, 8] and more
        for (const Open &node : open)
            if (node.count > 1) {
                int g = node.count <= 2 ? 0 : node.count <= 4 ? 1 : node.count <= 8 ? 2 : 3;
                largest_in_class[g] = std::max(largest_in_class[g], node.count);
            }
        std::vector<Open> next;
        for (const Open &node : open) {
            i64 n = node.count;
            members.assign(order + node.start, order + node.start + n);
            double lo[3], hi[3], cmin[3], cmax[3], extent[3];
            for (int c = 0; c < 3; ++c) {
                lo[c] = cmin[c] = inf<double>();
                hi[c] = cmax[c] = -inf<double>();
            }
            for (i64 m : members)
                for (int c = 0; c < 3; ++c) {
                    lo[c] = std::min(lo[c], box_lo[3 * m + c]);
                    hi[c] = std::max(hi[c], box_hi[3 * m + c]);
                    cmin[c] = std::min(cmin[c], centroid[3 * m + c]);
                    cmax[c] = std::max(cmax[c], centroid[3 * m + c]);
                }
            for (int c = 0; c < 3; ++c) {
                node_lo[3 * node.id + c] = lo[c];
                node_hi[3 * node.id + c] = hi[c];
                extent[c] = cmax[c] - cmin[c];
            }
            // The cheapest split by the binned surface area heuristic (bvh._split_costs).
            double cost = inf<double>();
            int axis = 0, split = 0, n_bins = 2;
            if (n > 1) {
                int g = n <= 2 ? 0 : n <= 4 ? 1 : n <= 8 ? 2 : 3;
                n_bins = (int)std::min<i64>(std::max<i64>(largest_in_class[g], 2), BINS);
                bins.assign(3 * n, 0);
                for (i64 j = 0; j < n; ++j)
                    for (int a = 0; a < 3; ++a) {
                        double scaled = (centroid[3 * members[j] + a] - cmin[a]) / extent[a] * n_bins;
                        double value = np_clip(extent[a] > 0 ? scaled : 0.0, 0.0, double(n_bins - 1));
                        bins[3 * j + a] = (int)(i64)value;
                    }
                double node_area = np_maximum(surface_area(lo, hi), std::numeric_limits<double>::min());
                bin_count.assign(n_bins, 0);
                bin_lo.assign(3 * n_bins, 0); bin_hi.assign(3 * n_bins, 0);
                left_lo.assign(3 * n_bins, 0); left_hi.assign(3 * n_bins, 0);
                right_lo.assign(3 * n_bins, 0); right_hi.assign(3 * n_bins, 0);
                for (int a = 0; a < 3; ++a) {
                    std::fill(bin_count.begin(), bin_count.end(), 0);
                    std::fill(bin_lo.begin(), bin_lo.end(), inf<double>());
                    std::fill(bin_hi.begin(), bin_hi.end(), -inf<double>());
                    for (i64 j = 0; j < n; ++j) {
                        int b = bins[3 * j + a];
                        ++bin_count[b];
                        for (int c = 0; c < 3; ++c) {
                            bin_lo[3 * b + c] = std::min(bin_lo[3 * b + c], box_lo[3 * members[j] + c]);
                            bin_hi[3 * b + c] = std::max(bin_hi[3 * b + c], box_hi[3 * members[j] + c]);
                        }
                    }
                    for (int b = 0; b < n_bins; ++b)
                        for (int c = 0; c < 3; ++c) {
                            left_lo[3 * b + c] = b ? np_minimum(left_lo[3 * (b - 1) + c], bin_lo[3 * b + c]) : bin_lo[c];
                            left_hi[3 * b + c] = b ? np_maximum(left_hi[3 * (b - 1) + c], bin_hi[3 * b + c]) : bin_hi[c];
                        }
                    for (int b = n_bins - 1; b >= 0; --b)
                        for (int c = 0; c < 3; ++c) {
                            bool last = b == n_bins - 1;
                            right_lo[3 * b + c] = last ? bin_lo[3 * b + c] : np_minimum(right_lo[3 * (b + 1) + c], bin_lo[3 * b + c]);
                            right_hi[3 * b + c] = last ? bin_hi[3 * b + c] : np_maximum(right_hi[3 * (b + 1) + c], bin_hi[3 * b + c]);
                        }
                    i64 left_count = 0;
                    for (int sp = 0; sp < n_bins - 1; ++sp) {
                        left_count += bin_count[sp];
                        i64 right_count = n - left_count;
                        if (left_count <= 0 || right_count <= 0) continue;
                        double left_area = surface_area(&left_lo[3 * sp], &left_hi[3 * sp]);
                        double right_area = surface_area(&right_lo[3 * (sp + 1)], &right_hi[3 * (sp + 1)]);
                        double c = TRAVERSAL_COST + ((double)left_count * left_area + (double)right_count * right_area) / node_area;
                        if (c < cost) {  // argmin: the first of equal costs, axis by axis, split by split
                            cost = c;
                            axis = a;
                            split = sp;
                        }
                    }
                }
            }
            bool coincide = !std::isfinite(cost);
            bool leaf = n == 1 || (n <= MAX_LEAF && (coincide || (double)n <= cost));
            if (leaf) {
                count[node.id] = n;
                first[node.id] = node.start;
                continue;
            }
            // Each primitive goes left or right, keeping its order within the side.
            placed.clear();
            i64 n_left = 0;
            for (i64 j = 0; j < n; ++j) {
                bool right = coincide ? j >= n / 2 : bins[3 * j + axis] > split;
                if (!right) order[node.start + n_left++] = members[j];
            }
            i64 r = n_left;
            for (i64 j = 0; j < n; ++j) {
                bool right = coincide ? j >= n / 2 : bins[3 * j + axis] > split;
                if (right) order[node.start + r++] = members[j];
            }
            first[node.id] = used;
            split_axis[node.id] = (int8_t)axis;
            next.push_back({used, node.start, n_left});
            next.push_back({used + 1, node.start + n_left, n - n_left});
            used += 2;
        }
        open.swap(next);
    }
    out.used = used;
    out.depth = depth;
}

// Primary rays through image positions x, y (pixels from the top-left corner): camera.rays_through.
template <class T> void primary_rays(const SceneDesc &s, i64 n, const double *x, const double *y, T *origins, T *directions) {
    const T *wo = (const T *)s.window_origin, *wu = (const T *)s.window_u, *wv = (const T *)s.window_v;
    const T *eye = (const T *)s.camera_eye, *forward = (const T *)s.camera_forward;
    T width = (T)s.width, height = (T)s.height;
    for (i64 i = 0; i < n; ++i) {
        T fx = (T)x[i] / width, fy = (T)y[i] / height;
        T on[3];
        for (int c = 0; c < 3; ++c) on[c] = (wo[c] + fx * wu[c]) + fy * wv[c];
        T *o = origins + 3 * i, *d = directions + 3 * i;
        if (s.orthographic) {
            for (int c = 0; c < 3; ++c) {
                o[c] = on[c];
                d[c] = forward[c];
            }
            continue;
        }
        T v[3] = {on[0] - eye[0], on[1] - eye[1], on[2] - eye[2]};
        T length = norm3(v);
        T divisor = length == 0 ? T(1) : length;
        for (int c = 0; c < 3; ++c) {
            o[c] = eye[c];
            d[c] = v[c] / divisor;
        }
    }
}

template <class T> void trace_at(const SceneDesc &s, i64 n, const double *x, const double *y, T *radiance, TraceOut &out) {
    std::vector<T> origins(3 * n), directions(3 * n);
    primary_rays(s, n, x, y, origins.data(), directions.data());
    trace<T>(s, n, origins.data(), directions.data(), radiance, out);
}

}  // namespace

extern "C" {

// radiance of the n primary rays through image positions x, y (float64, pixels) into radiance (n, 3).
int whitted_trace_at(const SceneDesc *scene, int64_t n, const double *x, const double *y, void *radiance, TraceOut *out) {
    try {
        if (scene->is_float32)
            trace_at<float>(*scene, n, x, y, (float *)radiance, *out);
        else
            trace_at<double>(*scene, n, x, y, (double *)radiance, *out);
    } catch (const std::bad_alloc &) {
        out->status = 2;
    }
    return 0;
}

// The primary rays alone (for the test that holds them to camera.rays_through).
void whitted_primary_rays(const SceneDesc *scene, int64_t n, const double *x, const double *y, void *origins, void *directions) {
    if (scene->is_float32)
        primary_rays<float>(*scene, n, x, y, (float *)origins, (float *)directions);
    else
        primary_rays<double>(*scene, n, x, y, (double *)origins, (double *)directions);
}


// radiance of n primary rays (origins, directions: (n, 3) in the scene's precision) into radiance (n, 3).
int whitted_trace(const SceneDesc *scene, int64_t n, const void *origins, const void *directions, void *radiance, TraceOut *out) {
    try {
        if (scene->is_float32)
            trace<float>(*scene, n, (const float *)origins, (const float *)directions, (float *)radiance, *out);
        else
            trace<double>(*scene, n, (const double *)origins, (const double *)directions, (double *)radiance, *out);
    } catch (const std::bad_alloc &) {
        out->status = 2;
    }
    return 0;
}

// The functions self_check compares with NumPy's: dot (einsum), norm, power, for n values.
void whitted_check(int64_t is_float32, int64_t n, const void *a, const void *b, void *dot, void *norm, void *power) {
    if (is_float32) {
        const float *x = (const float *)a, *y = (const float *)b;
        for (int64_t i = 0; i < n; ++i) {
            ((float *)dot)[i] = dot_einsum(x + 3 * i, y + 3 * i);
            ((float *)norm)[i] = norm3(x + 3 * i);
            ((float *)power)[i] = np_power(std::fabs(x[3 * i]), std::fabs(y[3 * i]) * 100.0f);
        }
    } else {
        const double *x = (const double *)a, *y = (const double *)b;
        for (int64_t i = 0; i < n; ++i) {
            ((double *)dot)[i] = dot_einsum(x + 3 * i, y + 3 * i);
            ((double *)norm)[i] = norm3(x + 3 * i);
            ((double *)power)[i] = np_power(std::fabs(x[3 * i]), std::fabs(y[3 * i]) * 100.0);
        }
    }
}

int whitted_build_bvh(int64_t p, const double *lo, const double *hi, double *node_lo, double *node_hi, int64_t *first,
                      int64_t *count, int8_t *axis, int64_t *order, int64_t *used_depth) {
    try {
        BuildOut out;
        build_bvh(p, lo, hi, node_lo, node_hi, first, count, axis, order, out);
        used_depth[0] = out.used;
        used_depth[1] = out.depth;
    } catch (const std::bad_alloc &) {
        return 2;
    }
    return 0;
}

// ellipsoid.geometry of n points on n unit spheres (the self-check holds it to NumPy's).
void whitted_ellipsoid_geometry(const SceneDesc *scene, int64_t n, const void *linear, const void *translation, const void *points,
                                void *out_points, void *out_normals) {
    for (int64_t i = 0; i < n; ++i) {
        if (scene->is_float32) {
            float *p = (float *)out_points + 3 * i;
            for (int c = 0; c < 3; ++c) p[c] = ((const float *)points)[3 * i + c];
            ellipsoid_geometry(*scene, (const float *)linear + 9 * i, (const float *)translation + 3 * i, p, (float *)out_normals + 3 * i);
        } else {
            double *p = (double *)out_points + 3 * i;
            for (int c = 0; c < 3; ++c) p[c] = ((const double *)points)[3 * i + c];
            ellipsoid_geometry(*scene, (const double *)linear + 9 * i, (const double *)translation + 3 * i, p, (double *)out_normals + 3 * i);
        }
    }
}

int64_t whitted_scene_size() { return (int64_t)sizeof(SceneDesc); }
}

// A module of its own name, so the library is found and loaded as the package's extension.
static struct PyModuleDef engine_module = {PyModuleDef_HEAD_INIT, "_engine", "whitted's compiled engine (loaded with ctypes)", -1, nullptr};
PyMODINIT_FUNC PyInit__engine(void) { return PyModule_Create(&engine_module); }
