// A minimal Whitted ray tracer on the kit: spheres, bounded planes, point and distant lights, shadows, mirrors.
//
//     g++ -std=c++17 -O2 -o example example.cpp
//     ./example SCENE.json OUTDIR [X Y ...]
//
// reads a handout's JSON scene and writes OUTDIR/<case>.png (8-bit sRGB) and, for each probe pixel X Y,
// OUTDIR/<case>.px<X>_<Y>.tree.json, the files a submission holds. The C++17 standard library and
// whitted_kit.hpp only. It follows docs/illumination.md for what it handles (the opaque shadow rule,
// reflection with constant kr) and refuses the rest: glass (kt > 0), Fresnel, ellipsoids, CSG, meshes and
// textures are yours to add. The same tracer as example.py, line for line.
#include "whitted_kit.hpp"

#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

namespace kit = whitted_kit;
using kit::Vec3;

static const double INF = std::numeric_limits<double>::infinity();
static const double SHADOW_END = 1 - std::ldexp(1.0, -26);  // a shadow ray to a point light ends just short of it

static double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
static Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
static Vec3 along(const Vec3& o, double t, const Vec3& d) { return {o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]}; }
static Vec3 scaled(const Vec3& v, double s) { return {v[0] * s, v[1] * s, v[2] * s}; }
static Vec3 divided(const Vec3& v, double s) { return {v[0] / s, v[1] / s, v[2] / s}; }
static Vec3 unit(const Vec3& v) { return divided(v, std::sqrt(dot(v, v))); }

struct Prim {
    bool sphere;
    std::string prim;
    int material;
    Vec3 center, normal, du, dv;  // du, dv: the plane's dual basis, (x - centre) . du = a
    double radius;
};

struct Tracer {
    kit::Scene scene;
    std::vector<Prim> prims;  // spheres before planes: the order that breaks ties between equal t

    explicit Tracer(const std::string& path) : scene(kit::load_scene(path)) {
        std::string problems;
        auto count = [&](size_t n, const char* what) { if (n) problems += std::to_string(n) + " " + what + ", "; };
        count(scene.ellipsoids.size(), "ellipsoids");
        count(scene.csg.size(), "csg");
        count(scene.meshes.size(), "meshes");
        count(scene.textures.size(), "textures");
        for (const auto& m : scene.materials)
            if (m.kt > 0 || m.fresnel != "none") problems += "material " + m.name + " (kt > 0 or Fresnel), ";
        if (!problems.empty()) throw kit::Error("this minimal tracer does not handle " + problems.substr(0, problems.size() - 2));
        for (const auto& s : scene.spheres) prims.push_back({true, s.prim, s.material, s.center, {}, {}, {}, s.radius});
        for (const auto& p : scene.planes) {
            Vec3 du = cross(p.half_v, p.normal), dv = cross(p.normal, p.half_u);
            prims.push_back({false, p.prim, p.material, p.center, p.normal, divided(du, dot(du, p.half_u)),
                             divided(dv, dot(dv, p.half_v)), 0});
        }
    }

    // The t of ray (o, d) on primitive i, nearest first (INF where it misses).
    std::pair<double, double> roots(size_t i, const Vec3& o, const Vec3& d) const {
        const Prim& p = prims[i];
        if (p.sphere) {
            Vec3 oc = sub(o, p.center);
            double b = dot(oc, d);
            Vec3 f = sub(oc, scaled(d, b));
            double disc = p.radius * p.radius - dot(f, f);
            if (disc < 0) return {INF, INF};
            double q = -(b + std::copysign(std::sqrt(disc), b));
            double c = dot(oc, oc) - p.radius * p.radius;
            double t0 = q, t1 = q != 0 ? c / q : q;
            return {std::min(t0, t1), std::max(t0, t1)};
        }
        double denominator = dot(d, p.normal);
        if (denominator == 0) return {INF, INF};
        double t = dot(sub(p.center, o), p.normal) / denominator;
        Vec3 x = sub(along(o, t, d), p.center);
        bool inside = std::fabs(dot(x, p.du)) <= 1 && std::fabs(dot(x, p.dv)) <= 1;
        return inside ? std::make_pair(t, INF) : std::make_pair(INF, INF);
    }

    // (t, index) of the first hit with 0 < t < t_max, not on primitive skip (the one the ray leaves).
    std::pair<double, int> nearest(const Vec3& o, const Vec3& d, int skip, double t_max = INF) const {
        std::pair<double, int> best{INF, -1};
        for (size_t i = 0; i < prims.size(); ++i) {
            if (static_cast<int>(i) == skip) continue;  // a ray leaving a sphere outwards, or a plane, cannot meet it again
            auto [t0, t1] = roots(i, o, d);
            for (double t : {t0, t1})
                if (0 < t && t < std::min(best.first, t_max)) { best = {t, static_cast<int>(i)}; break; }
        }
        return best;
    }

    kit::Rgb trace(const Vec3& o, const Vec3& d, int depth, const char* kind, double weight, double path_weight,
                   kit::Probe* probe, int parent, int skip) const {
        const kit::Settings& s = scene.settings;
        int r = probe ? probe->ray(kind, o, d, weight, parent) : -1;
        auto [t, index] = nearest(o, d, skip);
        if (index < 0) {
            if (probe) probe->color(r, s.background);
            return s.background;
        }
        const Prim& p = prims[index];
        Vec3 point = along(o, t, d), outward = p.normal;
        if (p.sphere) {
            outward = unit(sub(point, p.center));
            point = along(p.center, p.radius, outward);  // back onto the surface
        }
        bool entering = dot(d, outward) <= 0;
        Vec3 n = entering ? outward : scaled(outward, -1);  // the facing normal
        if (probe) probe->hit(r, t, p.prim, point, outward, entering);
        const kit::Material& m = scene.materials[p.material];
        kit::Rgb local{};
        for (size_t k = 0; k < 3; ++k) local[k] = m.ka * s.ambient[k] * m.diffuse_color[k];
        Vec3 v = scaled(d, -1);
        for (const kit::Light& light : scene.lights) {
            Vec3 l = light.direction;
            double t_max = INF;
            std::optional<double> length;
            if (light.kind == "point") {
                Vec3 to_light = sub(light.position, point);
                double distance = std::sqrt(dot(to_light, to_light));
                l = divided(to_light, distance);
                t_max = distance * SHADOW_END;
                length = distance;
            }
            double n_dot_l = dot(n, l);
            if (n_dot_l <= 0) continue;  // the light is behind the surface: no shadow ray
            auto [blocker_t, blocker] = nearest(point, l, index, t_max);
            double lit = blocker < 0 ? 1.0 : 0.0;
            if (probe) probe->shadow(r, light.prim, l, lit, length, blocker < 0 ? "" : prims[blocker].prim, blocker_t, point);
            Vec3 reflected_l = sub(scaled(n, 2 * n_dot_l), l);
            double highlight = m.ks * std::pow(std::max(0.0, dot(reflected_l, v)), m.specular_exponent);
            for (size_t k = 0; k < 3; ++k) local[k] += lit * light.color[k] * (m.kd * m.diffuse_color[k] * n_dot_l + highlight);
        }
        if (probe) probe->local(r, local);
        kit::Rgb color = local;
        if (depth < s.max_depth && m.kr > 0 && path_weight * m.kr >= s.min_weight) {
            Vec3 mirror = unit(sub(d, scaled(n, 2 * dot(d, n))));
            kit::Rgb child = trace(point, mirror, depth + 1, "reflected", m.kr, path_weight * m.kr, probe, r, index);
            for (size_t k = 0; k < 3; ++k) color[k] += m.kr * child[k];
        }
        if (probe) probe->color(r, color);
        return color;
    }
};

int main(int argc, char** argv) {
    if (argc < 3 || argc % 2 == 0) {
        std::cerr << "usage: example SCENE.json OUTDIR [X Y ...]\n";
        return 2;
    }
    try {
        Tracer tracer(argv[1]);
        std::string folder = argv[2], name = folder + "/" + tracer.scene.case_name;
        const kit::Settings& s = tracer.scene.settings;
        if (s.samples_per_pixel > 1)
            std::cerr << "example: traces 1 sample per pixel (the scene asks for " << s.samples_per_pixel << ")\n";
        std::filesystem::create_directories(folder);
        std::vector<double> pixels;
        for (int y = 0; y < s.height; ++y)
            for (int x = 0; x < s.width; ++x) {
                kit::Ray ray = kit::pixel_ray(tracer.scene, x, y);
                kit::Rgb c = tracer.trace(ray.origin, ray.direction, 1, "primary", 1, 1, nullptr, -1, -1);
                pixels.insert(pixels.end(), c.begin(), c.end());
            }
        kit::write_png(name + ".png", s.width, s.height, pixels);
        for (int i = 3; i + 1 < argc; i += 2) {
            int x = std::stoi(argv[i]), y = std::stoi(argv[i + 1]);
            kit::Snapshot snap("whitted kit example.cpp");
            kit::Probe& probe = snap.probe(x, y);
            kit::Ray ray = kit::pixel_ray(tracer.scene, x, y);
            tracer.trace(ray.origin, ray.direction, 1, "primary", 1, 1, &probe, -1, -1);
            snap.write(name + ".px" + std::to_string(x) + "_" + std::to_string(y) + ".tree.json");
        }
    } catch (const kit::Error& error) {
        std::cerr << "example: " << error.what() << "\n";
        return 2;
    }
    return 0;
}
