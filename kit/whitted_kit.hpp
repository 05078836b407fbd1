// whitted_kit.hpp: the student kit for C++17, one header, the standard library only.
//
// Read a handout's JSON scene, record the ray tree of a probe pixel as your
// recursion visits it, and write a snapshot that `whitted validate-trace`
// accepts. The Python module whitted_kit.py has the same API.
//
//     #include "whitted_kit.hpp"
//     namespace kit = whitted_kit;
//
//     kit::Scene scene = kit::load_scene("scenes/one-level.json");
//     kit::Snapshot snap("my-tracer 1.0");
//     kit::Probe& probe = snap.probe(100, 40);          // pixel (100, 40): column 100, row 40 from the top
//     kit::Ray primary = kit::pixel_ray(scene, 100, 40);
//     int r = probe.ray("primary", primary.origin, primary.direction);   // an id; children pass it as parent
//     probe.hit(r, t, prim, point, normal, entering);
//     probe.shadow(r, light, direction, transmittance, distance);        // std::nullopt for a distant light
//     probe.local(r, local_rgb);
//     probe.color(r, returned_rgb);
//     snap.write("one-level.px100_40.tree.json");
//
// Numbers are written so that they read back as the same doubles (the
// shortest of %.1g ... %.17g that does), names are JSON-escaped, and NaN or
// infinity is refused (kit::Error) when it is recorded, naming the ray and
// the field. Also here: a small JSON parser (kit::Json), the camera's primary
// rays (pixel_ray), PFM and PPM readers for the textures, and a PNG writer
// (write_png: 8-bit sRGB, stored zlib blocks, about 60 lines).
#pragma once

#include <algorithm>
#include <array>
#include <clocale>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace whitted_kit {

using Vec3 = std::array<double, 3>;
using Rgb = std::array<double, 3>;
using Matrix4 = std::array<std::array<double, 4>, 4>;

inline constexpr const char* SCENE_FORMAT = "whitted-scene";
inline constexpr int SCENE_VERSION = 1;
inline constexpr const char* TREE_FORMAT = "whitted-ray-tree";
inline constexpr int TREE_VERSION = 1;
inline constexpr double UNIT_TOLERANCE = 1e-3;  // how far from 1 a direction's or normal's length may be

struct Error : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// ------------------------------------------------------------------ numbers, locale-proof

// strtod and snprintf follow the C locale's decimal point; JSON's is always '.'.
inline char locale_point() { return std::localeconv()->decimal_point[0]; }

inline double parse_double(std::string text) {
    std::replace(text.begin(), text.end(), '.', locale_point());
    char* end = nullptr;
    double value = std::strtod(text.c_str(), &end);
    if (end != text.c_str() + text.size()) throw Error("not a number: " + text);
    return value;
}

// The shortest decimal that reads back as the same double (at most 17 significant digits).
inline std::string format_double(double value) {
    if (!std::isfinite(value)) throw Error("JSON has no NaN or infinity");
    if (value == 0) return "0.0";
    char buffer[40];
    for (int digits = 1; digits <= 17; ++digits) {
        std::snprintf(buffer, sizeof buffer, "%.*g", digits, value);
        std::string text(buffer);
        std::replace(text.begin(), text.end(), locale_point(), '.');
        if (digits == 17 || parse_double(text) == value) return text;
    }
    return "0.0";  // not reached
}

// ------------------------------------------------------------------ JSON

class Json {
public:
    enum class Type { Null, Bool, Number, String, Array, Object };

    Type type() const { return type_; }
    bool is_null() const { return type_ == Type::Null; }
    bool boolean() const { expect(Type::Bool, "true or false"); return bool_; }
    double number() const { expect(Type::Number, "a number"); return number_; }
    int integer() const { return static_cast<int>(number()); }
    const std::string& string() const { expect(Type::String, "a string"); return string_; }
    const std::vector<Json>& array() const { expect(Type::Array, "a list"); return array_; }
    size_t size() const { return type_ == Type::Object ? object_.size() : array().size(); }
    const Json& operator[](size_t i) const {
        if (i >= array().size()) throw Error("JSON list index " + std::to_string(i) + " out of range");
        return array_[i];
    }
    bool has(const std::string& key) const {
        if (type_ != Type::Object) return false;
        for (const auto& item : object_) if (item.first == key) return true;
        return false;
    }
    const Json& operator[](const std::string& key) const {
        expect(Type::Object, "an object");
        for (const auto& item : object_) if (item.first == key) return item.second;
        throw Error("JSON object has no key \"" + key + "\"");
    }
    const std::vector<std::pair<std::string, Json>>& items() const { expect(Type::Object, "an object"); return object_; }
    Vec3 vec3() const { return {(*this)[0].number(), (*this)[1].number(), (*this)[2].number()}; }
    Matrix4 matrix4() const {
        Matrix4 m{};
        for (size_t i = 0; i < 4; ++i) for (size_t j = 0; j < 4; ++j) m[i][j] = (*this)[i][j].number();
        return m;
    }

    static Json parse(const std::string& text) {
        size_t at = 0;
        Json value = parse_value(text, at, 0);
        skip_space(text, at);
        if (at != text.size()) fail(text, at, "text after the JSON value");
        return value;
    }

private:
    Type type_ = Type::Null;
    bool bool_ = false;
    double number_ = 0;
    std::string string_;
    std::vector<Json> array_;
    std::vector<std::pair<std::string, Json>> object_;

    void expect(Type type, const char* what) const {
        if (type_ != type) throw Error(std::string("JSON value is not ") + what);
    }
    [[noreturn]] static void fail(const std::string& text, size_t at, const std::string& what) {
        size_t line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(std::min(at, text.size())), '\n');
        throw Error("JSON: " + what + " (line " + std::to_string(line) + ")");
    }
    static void skip_space(const std::string& s, size_t& at) {
        while (at < s.size() && (s[at] == ' ' || s[at] == '\n' || s[at] == '\r' || s[at] == '\t')) ++at;
    }
    static void append_utf8(std::string& out, unsigned long code) {
        if (code < 0x80) { out += static_cast<char>(code); }
        else if (code < 0x800) { out += static_cast<char>(0xC0 | (code >> 6)); out += static_cast<char>(0x80 | (code & 0x3F)); }
        else if (code < 0x10000) {
            out += static_cast<char>(0xE0 | (code >> 12)); out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
            out += static_cast<char>(0x80 | (code & 0x3F));
        } else {
            out += static_cast<char>(0xF0 | (code >> 18)); out += static_cast<char>(0x80 | ((code >> 12) & 0x3F));
            out += static_cast<char>(0x80 | ((code >> 6) & 0x3F)); out += static_cast<char>(0x80 | (code & 0x3F));
        }
    }
    static unsigned long hex4(const std::string& s, size_t& at) {
        if (at + 4 > s.size()) fail(s, at, "a short \\u escape");
        unsigned long code = std::strtoul(s.substr(at, 4).c_str(), nullptr, 16);
        at += 4;
        return code;
    }
    static std::string parse_string(const std::string& s, size_t& at) {
        std::string out;
        ++at;  // the opening quote
        while (true) {
            if (at >= s.size()) fail(s, at, "a string without its closing quote");
            char c = s[at++];
            if (c == '"') return out;
            if (c != '\\') { out += c; continue; }
            if (at >= s.size()) fail(s, at, "a string without its closing quote");
            char e = s[at++];
            switch (e) {
                case '"': out += '"'; break;
                case '\\': out += '\\'; break;
                case '/': out += '/'; break;
                case 'b': out += '\b'; break;
                case 'f': out += '\f'; break;
                case 'n': out += '\n'; break;
                case 'r': out += '\r'; break;
                case 't': out += '\t'; break;
                case 'u': {
                    unsigned long code = hex4(s, at);
                    if (code >= 0xD800 && code < 0xDC00 && at + 1 < s.size() && s[at] == '\\' && s[at + 1] == 'u') {
                        at += 2;
                        code = 0x10000 + ((code - 0xD800) << 10) + (hex4(s, at) - 0xDC00);
                    }
                    append_utf8(out, code);
                    break;
                }
                default: fail(s, at, std::string("an unknown escape \\") + e);
            }
        }
    }
    static Json parse_value(const std::string& s, size_t& at, int depth) {
        if (depth > 1000) fail(s, at, "nested too deeply");
        skip_space(s, at);
        if (at >= s.size()) fail(s, at, "a value is missing");
        Json v;
        char c = s[at];
        if (c == '{') {
            v.type_ = Type::Object;
            ++at;
            skip_space(s, at);
            if (at < s.size() && s[at] == '}') { ++at; return v; }
            while (true) {
                skip_space(s, at);
                if (at >= s.size() || s[at] != '"') fail(s, at, "a key (a string) is expected");
                std::string key = parse_string(s, at);
                skip_space(s, at);
                if (at >= s.size() || s[at] != ':') fail(s, at, "':' is expected after a key");
                ++at;
                v.object_.emplace_back(key, parse_value(s, at, depth + 1));
                skip_space(s, at);
                if (at < s.size() && s[at] == ',') { ++at; continue; }
                if (at < s.size() && s[at] == '}') { ++at; return v; }
                fail(s, at, "',' or '}' is expected");
            }
        }
        if (c == '[') {
            v.type_ = Type::Array;
            ++at;
            skip_space(s, at);
            if (at < s.size() && s[at] == ']') { ++at; return v; }
            while (true) {
                v.array_.push_back(parse_value(s, at, depth + 1));
                skip_space(s, at);
                if (at < s.size() && s[at] == ',') { ++at; continue; }
                if (at < s.size() && s[at] == ']') { ++at; return v; }
                fail(s, at, "',' or ']' is expected");
            }
        }
        if (c == '"') { v.type_ = Type::String; v.string_ = parse_string(s, at); return v; }
        if (s.compare(at, 4, "true") == 0) { v.type_ = Type::Bool; v.bool_ = true; at += 4; return v; }
        if (s.compare(at, 5, "false") == 0) { v.type_ = Type::Bool; at += 5; return v; }
        if (s.compare(at, 4, "null") == 0) { at += 4; return v; }
        size_t start = at;
        while (at < s.size() && std::strchr("+-0123456789.eE", s[at])) ++at;
        if (start == at) fail(s, at, std::string("an unexpected character '") + c + "'");
        v.type_ = Type::Number;
        v.number_ = parse_double(s.substr(start, at - start));
        return v;
    }
};

inline std::string read_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path + ": cannot be read");
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}

// ------------------------------------------------------------------ the JSON scene

struct Settings {
    int width = 0, height = 0, max_depth = 1, samples_per_pixel = 1;
    double seed = 0;
    Rgb background{}, ambient{};
    std::string shadow_rule, texture_filter;
    double min_weight = 0, ray_budget = 0, adaptive_threshold = 0;
};
struct Camera {
    std::string prim, projection;
    Vec3 eye{}, forward{}, up{}, window_origin{}, window_u{}, window_v{};
};
struct TextureInput {
    std::string input;  // diffuse_color, ks or kr: the coefficient the texture replaces
    int texture = 0;    // index into Scene::textures
    std::string channel;  // r, g, b, a or rgb
};
struct Material {
    std::string name;
    Rgb diffuse_color{};
    double ka = 0, kd = 0, ks = 0, specular_exponent = 0, kr = 0, kt = 0, ior = 1;
    std::string fresnel;
    std::vector<TextureInput> textures;
};
struct Light {
    std::string prim, kind;  // kind: point (position) or distant (direction: unit, towards the light)
    Rgb color{};
    Vec3 position{}, direction{};
    double radius = 0;
};
struct Sphere { std::string prim; Vec3 center{}; double radius = 0; int material = 0; };
struct Quadric { std::string prim; Matrix4 object_to_world{}, world_to_object{}; int material = 0; };  // the unit sphere's image
struct Plane { std::string prim; Vec3 center{}, half_u{}, half_v{}, normal{}; int material = 0; };
struct CsgNode {
    std::string operation;  // "operand" (a leaf), "union", "intersection" or "difference" (left minus right)
    int operand = -1, left = -1, right = -1;  // an operand index; child nodes' indices (earlier in nodes)
};
struct CsgSolid {
    std::string prim;
    std::vector<Quadric> operands;
    std::vector<CsgNode> nodes;  // children before parents; the root is the last
};
struct Mesh {
    std::string prim;
    std::vector<std::array<Vec3, 3>> vertices, normals;  // normals empty: flat triangles
    std::vector<std::array<std::array<double, 2>, 3>> st;  // empty: no st
    std::vector<int> materials;  // one per triangle
};
struct Texture {
    std::string name, kind, filter;  // kind: image, checker, stripes, bricks or noise
    std::array<std::array<double, 3>, 2> st_transform{};  // (s, t) = M (u, v, 1)
    std::array<double, 4> scale{}, bias{};
    int width = 0, height = 0;  // images
    std::array<std::string, 2> wrap;
    std::string pfm, ppm, png, alpha;  // images: the files' paths ("" alpha: opaque)
    Json json;  // every field, procedural parameters too: json["frequency"].number()
};
struct Scene {
    std::string case_name, folder;
    Settings settings;
    Camera camera;
    std::vector<Material> materials;
    std::vector<Light> lights;
    std::vector<Sphere> spheres;
    std::vector<Quadric> ellipsoids;
    std::vector<Plane> planes;
    std::vector<CsgSolid> csg;
    std::vector<Mesh> meshes;
    std::vector<Texture> textures;
    Json json;  // the whole document
};

inline int csg_nodes(const Json& node, CsgSolid& solid) {
    CsgNode out;
    if (node.has("operand")) {
        out.operation = "operand";
        out.operand = node["operand"].integer();
    } else {
        out.operation = node["operation"].string();
        out.left = csg_nodes(node["left"], solid);
        out.right = csg_nodes(node["right"], solid);
    }
    solid.nodes.push_back(out);
    return static_cast<int>(solid.nodes.size()) - 1;
}

inline Quadric quadric(const Json& q) {
    return {q["prim"].string(), q["object_to_world"].matrix4(), q["world_to_object"].matrix4(), q["material"].integer()};
}

inline Scene load_scene(const std::string& path) {
    Scene scene;
    Json d = Json::parse(read_file(path));
    if (!d.has("format") || d["format"].string() != SCENE_FORMAT) throw Error(path + ": not a whitted JSON scene");
    if (d["version"].integer() != SCENE_VERSION) throw Error(path + ": a JSON scene of another version; this kit reads version 1");
    size_t slash = path.find_last_of("/\\");
    scene.folder = slash == std::string::npos ? "." : path.substr(0, slash);
    scene.case_name = d.has("case") ? d["case"].string() : "";
    const Json& s = d["settings"];
    scene.settings = {s["width"].integer(), s["height"].integer(), s["max_depth"].integer(), s["samples_per_pixel"].integer(),
                      s["seed"].number(), s["background"].vec3(), s["ambient"].vec3(), s["shadow_rule"].string(),
                      s["texture_filter"].string(), s["min_weight"].number(), s["ray_budget"].number(),
                      s["adaptive_threshold"].number()};
    const Json& c = d["camera"];
    scene.camera = {c["prim"].string(), c["projection"].string(), c["eye"].vec3(), c["forward"].vec3(), c["up"].vec3(),
                    c["window_origin"].vec3(), c["window_u"].vec3(), c["window_v"].vec3()};
    for (const Json& m : d["materials"].array()) {
        Material out{m["name"].string(), m["diffuse_color"].vec3(), m["ka"].number(), m["kd"].number(), m["ks"].number(),
                     m["specular_exponent"].number(), m["kr"].number(), m["kt"].number(), m["ior"].number(),
                     m["fresnel"].string(), {}};
        for (const Json& t : m["textures"].array())
            out.textures.push_back({t["input"].string(), t["texture"].integer(), t["channel"].string()});
        scene.materials.push_back(out);
    }
    for (const Json& l : d["lights"].array()) {
        Light out{l["prim"].string(), l["kind"].string(), l["color"].vec3(), {}, {}, 0};
        if (l.has("position")) out.position = l["position"].vec3();
        if (l.has("direction")) out.direction = l["direction"].vec3();
        if (l.has("radius")) out.radius = l["radius"].number();
        scene.lights.push_back(out);
    }
    for (const Json& p : d["spheres"].array())
        scene.spheres.push_back({p["prim"].string(), p["center"].vec3(), p["radius"].number(), p["material"].integer()});
    for (const Json& p : d["ellipsoids"].array()) scene.ellipsoids.push_back(quadric(p));
    for (const Json& p : d["planes"].array())
        scene.planes.push_back({p["prim"].string(), p["center"].vec3(), p["half_u"].vec3(), p["half_v"].vec3(),
                                p["normal"].vec3(), p["material"].integer()});
    for (const Json& p : d["csg"].array()) {
        CsgSolid solid{p["prim"].string(), {}, {}};
        for (const Json& q : p["operands"].array()) solid.operands.push_back(quadric(q));
        csg_nodes(p["root"], solid);
        scene.csg.push_back(solid);
    }
    for (const Json& p : d["meshes"].array()) {
        Mesh mesh{p["prim"].string(), {}, {}, {}, {}};
        auto triangle = [](const Json& t) { return std::array<Vec3, 3>{t[0].vec3(), t[1].vec3(), t[2].vec3()}; };
        for (const Json& t : p["vertices"].array()) mesh.vertices.push_back(triangle(t));
        if (!p["normals"].is_null()) for (const Json& t : p["normals"].array()) mesh.normals.push_back(triangle(t));
        if (!p["st"].is_null())
            for (const Json& t : p["st"].array()) {
                std::array<std::array<double, 2>, 3> st{};
                for (size_t k = 0; k < 3; ++k) st[k] = {t[k][0].number(), t[k][1].number()};
                mesh.st.push_back(st);
            }
        for (const Json& m : p["materials"].array()) mesh.materials.push_back(m.integer());
        scene.meshes.push_back(mesh);
    }
    for (const Json& t : d["textures"].array()) {
        Texture out;
        out.name = t["name"].string();
        out.kind = t["kind"].string();
        out.filter = t["filter"].string();
        for (size_t i = 0; i < 2; ++i) out.st_transform[i] = t["st_transform"][i].vec3();
        for (size_t i = 0; i < 4; ++i) { out.scale[i] = t["scale"][i].number(); out.bias[i] = t["bias"][i].number(); }
        if (out.kind == "image") {
            out.width = t["width"].integer();
            out.height = t["height"].integer();
            out.wrap = {t["wrap"][0].string(), t["wrap"][1].string()};
            out.pfm = scene.folder + "/" + t["files"]["pfm"].string();
            out.ppm = scene.folder + "/" + t["files"]["ppm"].string();
            out.png = scene.folder + "/" + t["files"]["png"].string();
            if (!t["alpha"].is_null()) out.alpha = scene.folder + "/" + t["alpha"].string();
        }
        out.json = t;
        scene.textures.push_back(out);
    }
    scene.json = d;
    return scene;
}

struct Ray { Vec3 origin, direction; };

// The primary ray through point (sx, sy) of pixel (x, y), (0.5, 0.5) its centre: the point is
// window_origin + (x + sx)/width window_u + (y + sy)/height window_v; a perspective ray starts at
// the eye and passes through it, an orthographic one starts there and goes along forward.
inline Ray pixel_ray(const Scene& scene, int x, int y, double sx = 0.5, double sy = 0.5) {
    const Camera& c = scene.camera;
    double fx = (x + sx) / scene.settings.width, fy = (y + sy) / scene.settings.height;
    Vec3 point{};
    for (size_t k = 0; k < 3; ++k) point[k] = c.window_origin[k] + fx * c.window_u[k] + fy * c.window_v[k];
    if (c.projection == "orthographic") return {point, c.forward};
    Vec3 d{point[0] - c.eye[0], point[1] - c.eye[1], point[2] - c.eye[2]};
    double length = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    return {c.eye, {d[0] / length, d[1] / length, d[2] / length}};
}

// ------------------------------------------------------------------ images

struct Image {
    int width = 0, height = 0, channels = 0;
    std::vector<float> data;  // rows from the top
    const float* texel(int x, int y) const { return &data[(static_cast<size_t>(y) * width + x) * channels]; }
};

inline std::vector<std::string> pnm_header(std::istream& in, int count) {
    std::vector<std::string> tokens;
    std::string token;
    char c;
    while (static_cast<int>(tokens.size()) < count && in.get(c)) {
        if (c == '#') { std::string skip; std::getline(in, skip); continue; }
        if (std::isspace(static_cast<unsigned char>(c))) {
            if (!token.empty()) { tokens.push_back(token); token.clear(); }
        } else {
            token += c;
        }
    }
    if (static_cast<int>(tokens.size()) < count) throw Error("truncated image header");
    return tokens;
}

// A PFM file (PF colour or Pf grey, float32): the exact linear texels, rows from the top.
inline Image read_pfm(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path + ": cannot be read");
    auto h = pnm_header(in, 4);
    if (h[0] != "PF" && h[0] != "Pf") throw Error(path + ": not a PFM file");
    Image image{std::stoi(h[1]), std::stoi(h[2]), h[0] == "PF" ? 3 : 1, {}};
    bool little = parse_double(h[3]) < 0;
    size_t row = static_cast<size_t>(image.width) * image.channels;
    std::vector<unsigned char> raw(4 * row * image.height);
    if (!in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size()))) throw Error(path + ": truncated PFM");
    image.data.resize(row * image.height);
    for (int y = 0; y < image.height; ++y)
        for (size_t i = 0; i < row; ++i) {
            const unsigned char* b = &raw[4 * (static_cast<size_t>(image.height - 1 - y) * row + i)];  // PFM: bottom row first
            uint32_t bits = little ? (b[0] | b[1] << 8 | b[2] << 16 | static_cast<uint32_t>(b[3]) << 24)
                                   : (b[3] | b[2] << 8 | b[1] << 16 | static_cast<uint32_t>(b[0]) << 24);
            std::memcpy(&image.data[y * row + i], &bits, 4);
        }
    return image;
}

// A binary 8-bit PPM (P6) as codes 0-255; the handout's are sRGB-encoded (decode them with srgb_decode(code / 255.0)).
inline Image read_ppm(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path + ": cannot be read");
    auto h = pnm_header(in, 4);
    if (h[0] != "P6" || std::stoi(h[3]) > 255) throw Error(path + ": not an 8-bit binary PPM (P6)");
    Image image{std::stoi(h[1]), std::stoi(h[2]), 3, {}};
    std::vector<unsigned char> raw(3 * static_cast<size_t>(image.width) * image.height);
    if (!in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size()))) throw Error(path + ": truncated PPM");
    image.data.assign(raw.begin(), raw.end());
    return image;
}

inline double srgb_encode(double linear) {
    double v = std::min(std::max(linear, 0.0), 1.0);
    return v <= 0.0031308 ? v * 12.92 : 1.055 * std::pow(v, 1 / 2.4) - 0.055;
}
inline double srgb_decode(double encoded) {
    return encoded <= 0.04045 ? encoded / 12.92 : std::pow((encoded + 0.055) / 1.055, 2.4);
}

// The tiny PNG writer: 8-bit RGB, sRGB-encoded from linear values (width * height * 3, rows from the top),
// in stored (uncompressed) deflate blocks of a zlib stream, with the CRC-32 and Adler-32 checksums PNG needs.
inline uint32_t crc32(const std::vector<unsigned char>& bytes, size_t from) {
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = from; i < bytes.size(); ++i) {
        crc ^= bytes[i];
        for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return crc ^ 0xFFFFFFFFu;
}

inline void write_png(const std::string& path, int width, int height, const std::vector<double>& linear_rgb) {
    if (linear_rgb.size() != static_cast<size_t>(width) * height * 3) throw Error(path + ": the pixel count is not width x height x 3");
    std::vector<unsigned char> raw;  // each row: filter byte 0, then R G B codes
    for (int y = 0; y < height; ++y) {
        raw.push_back(0);
        for (int i = 0; i < width * 3; ++i) {
            double value = linear_rgb[static_cast<size_t>(y) * width * 3 + i];
            if (!std::isfinite(value))
                throw Error(path + ": pixel (" + std::to_string(i / 3) + ", " + std::to_string(y) + ") is not finite; refusing to write it");
            raw.push_back(static_cast<unsigned char>(std::lround(srgb_encode(value) * 255)));
        }
    }
    std::vector<unsigned char> z{0x78, 0x01};  // zlib header: deflate, no compression
    uint32_t a = 1, b = 0;
    for (size_t at = 0; at < raw.size(); at += 65535) {  // raw holds at least one row's filter byte
        auto n = static_cast<uint16_t>(std::min<size_t>(65535, raw.size() - at));
        auto complement = static_cast<uint16_t>(~n);
        z.push_back(at + n >= raw.size() ? 1 : 0);  // BFINAL on the last block; BTYPE 00 (stored)
        z.insert(z.end(), {static_cast<unsigned char>(n & 0xFF), static_cast<unsigned char>(n >> 8),
                           static_cast<unsigned char>(complement & 0xFF), static_cast<unsigned char>(complement >> 8)});
        for (size_t i = at; i < at + n; ++i) { z.push_back(raw[i]); a = (a + raw[i]) % 65521; b = (b + a) % 65521; }
    }
    uint32_t adler = (b << 16) | a;
    for (int shift = 24; shift >= 0; shift -= 8) z.push_back((adler >> shift) & 0xFF);
    std::vector<unsigned char> png{0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    auto chunk = [&png](const char* kind, const std::vector<unsigned char>& data) {
        for (int shift = 24; shift >= 0; shift -= 8) png.push_back((data.size() >> shift) & 0xFF);
        size_t start = png.size();
        png.insert(png.end(), kind, kind + 4);
        png.insert(png.end(), data.begin(), data.end());
        uint32_t crc = crc32(png, start);
        for (int shift = 24; shift >= 0; shift -= 8) png.push_back((crc >> shift) & 0xFF);
    };
    std::vector<unsigned char> header;
    for (uint32_t v : {static_cast<uint32_t>(width), static_cast<uint32_t>(height)})
        for (int shift = 24; shift >= 0; shift -= 8) header.push_back((v >> shift) & 0xFF);
    header.insert(header.end(), {8, 2, 0, 0, 0});  // 8 bits, RGB, deflate, no filter method, no interlace
    chunk("IHDR", header);
    chunk("IDAT", z);
    chunk("IEND", {});
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
    if (!out) throw Error(path + ": cannot be written");
}

// ------------------------------------------------------------------ snapshots

inline std::string json_string(const std::string& text) {
    std::string out = "\"";
    for (unsigned char c : text) {
        if (c == '"') out += "\\\"";
        else if (c == '\\') out += "\\\\";
        else if (c < 0x20) { char buffer[8]; std::snprintf(buffer, sizeof buffer, "\\u%04x", c); out += buffer; }
        else out += static_cast<char>(c);
    }
    return out + "\"";
}

struct Shadow {
    std::string light;
    std::optional<Vec3> origin;
    Vec3 direction{};
    std::optional<double> length;  // nullopt: a distant light
    double transmittance = 1;
    std::string blocked_by;  // "": nothing on the shadow ray
    double blocked_t = 0;
};
struct CsgOperandSpan { std::string prim; std::optional<std::array<double, 2>> span; };
struct Hit {
    double t = 0;
    std::string prim;
    Vec3 point{}, normal{};
    bool entering = true;
    std::optional<Rgb> local;
    std::vector<Shadow> shadows;
    std::optional<double> fresnel;
    bool total_internal_reflection = false;
    std::optional<Material> material;
    bool has_csg = false;
    std::string csg_solid, csg_operand;
    std::vector<CsgOperandSpan> csg_operands;
    std::vector<std::array<double, 2>> csg_spans;
};
struct RayRecord {
    std::string kind;
    int depth = 1;
    Vec3 origin{}, direction{};
    double weight = 1;
    std::optional<Rgb> color;
    std::optional<Hit> hit;
    int parent = -1;
    std::vector<int> children;
};

// The ray tree of one probe (a pixel, or rays of your choosing): rays by the ids ray() returns.
class Probe {
public:
    std::string label;
    bool has_pixel = false;
    int x = 0, y = 0;

    // Record a ray; returns its id. A primary ray has no parent (parent -1; each is one sample of the pixel);
    // a reflected or refracted one names the ray at whose hit it starts, and weight is its attenuation.
    int ray(const std::string& kind, const Vec3& origin, const Vec3& direction, double weight = 1.0, int parent = -1) {
        if (kind != "primary" && kind != "reflected" && kind != "refracted")
            throw Error("probe " + label + ": a ray's kind is primary, reflected or refracted, got \"" + kind + "\"");
        if ((kind == "primary") != (parent < 0))
            throw Error("probe " + label + ": a primary ray has no parent (-1) and every other ray has one");
        RayRecord record;
        record.kind = kind;
        std::string what = "probe " + label + ", a " + kind + " ray";
        if (parent >= 0) {
            RayRecord& above = get(parent, "the parent of a " + kind + " ray");
            if (!above.hit) throw Error(path(parent) + ": a " + kind + " ray starts at a hit; record the parent's hit first");
            for (int c : above.children)
                if (rays_[c].kind == kind) throw Error(path(parent) + ": already has a " + kind + " ray");
            record.depth = above.depth + 1;
        }
        record.origin = vector(origin, what + ": origin");
        record.direction = vector(direction, what + ": direction", true);
        record.weight = at_least(weight, what + ": weight", 0);
        record.parent = parent;
        rays_.push_back(record);
        int id = static_cast<int>(rays_.size()) - 1;
        if (parent >= 0) rays_[parent].children.push_back(id);
        return id;
    }
    // The ray hit prim (its USD path; for a CSG solid, the solid's) at point = origin + t direction;
    // normal is the unit outward normal there, entering is true when the ray meets it from outside.
    void hit(int ray, double t, const std::string& prim, const Vec3& point, const Vec3& normal, bool entering) {
        RayRecord& r = get(ray, "hit");
        std::string where = path(ray);
        if (r.hit) throw Error(where + ": has a hit already");
        Hit h;
        h.t = at_least(t, where + ": hit.t", 0);
        h.prim = name(prim, where + ": hit.prim");
        h.point = vector(point, where + ": hit.point");
        h.normal = vector(normal, where + ": hit.normal", true);
        h.entering = entering;
        r.hit = h;
    }
    // A shadow ray towards light (its prim path), one per light with N.L > 0, in light order: length is the
    // distance to a point light (nullopt for a distant one), transmittance the shadow factor S (1 lit, 0 blocked),
    // blocked_by and blocked_t the first primitive on the shadow ray and its t ("" when nothing is in the way).
    void shadow(int ray, const std::string& light, const Vec3& direction, double transmittance,
                std::optional<double> length = std::nullopt, const std::string& blocked_by = "", double blocked_t = 0,
                std::optional<Vec3> origin = std::nullopt) {
        Hit& h = hit_of(ray, "a shadow ray");
        std::string where = path(ray) + ": shadow ray to " + light;
        Shadow s;
        s.light = name(light, where + ": light");
        s.direction = vector(direction, where + ": direction", true);
        if (length) s.length = at_least(*length, where + ": length", 0);
        s.transmittance = at_least(transmittance, where + ": transmittance", 0);
        if (s.transmittance > 1) throw Error(where + ": transmittance must be in [0, 1]");
        if (origin) s.origin = vector(*origin, where + ": origin");
        s.blocked_by = blocked_by;
        if (!blocked_by.empty()) s.blocked_t = at_least(blocked_t, where + ": blocked_t", 0);
        h.shadows.push_back(s);
    }
    // The hit's local illumination (ambient, diffuse and specular, shadows included), linear RGB.
    void local(int ray, const Rgb& rgb) { hit_of(ray, "the local colour").local = colour(rgb, path(ray) + ": hit.local"); }
    // Optional: the Fresnel reflectance F used at the hit (0 without Fresnel) and whether the ray was totally reflected.
    void fresnel(int ray, double reflectance, bool total_internal_reflection = false) {
        Hit& h = hit_of(ray, "fresnel");
        h.fresnel = at_least(reflectance, path(ray) + ": hit.fresnel", 0);
        if (*h.fresnel > 1) throw Error(path(ray) + ": hit.fresnel must be in [0, 1]");
        h.total_internal_reflection = total_internal_reflection;
    }
    // Optional: the material at the hit, as the JSON scene gives it.
    void material(int ray, const Material& m) { hit_of(ray, "the material").material = m; }
    // Optional, at a hit on a CSG solid: each operand's span along the ray (or nullopt), and the solid's spans.
    void csg(int ray, const std::string& solid, const std::string& operand, const std::vector<CsgOperandSpan>& operands,
             const std::vector<std::array<double, 2>>& spans) {
        Hit& h = hit_of(ray, "csg");
        std::string where = path(ray) + ": hit.csg";
        for (const auto& o : operands) if (o.span) for (double t : *o.span) finite(t, where + ".operands");
        for (const auto& s : spans) for (double t : s) finite(t, where + ".spans");
        h.has_csg = true;
        h.csg_solid = name(solid, where + ".solid");
        h.csg_operand = name(operand, where + ".operand");
        h.csg_operands = operands;
        h.csg_spans = spans;
    }
    // The colour the ray returns: local + the children's weighted colours, or the background if it escaped.
    void color(int ray, const Rgb& rgb) { get(ray, "color").color = colour(rgb, path(ray) + ": color"); }
    // Optional: the probe's colour (the pixel's value); by default the mean of its samples' colours.
    void pixel_color(const Rgb& rgb) { pixel_color_ = colour(rgb, "probe " + label + ": color"); }

    std::string to_json(int indent) const {
        std::vector<int> roots;
        for (size_t i = 0; i < rays_.size(); ++i) if (rays_[i].parent < 0) roots.push_back(static_cast<int>(i));
        if (roots.empty()) throw Error("probe " + label + ": no rays recorded");
        Rgb mean{};
        for (int r : roots) {
            if (!rays_[r].color) throw Error(path(r) + ": has no colour; call color() for every ray");
            for (size_t k = 0; k < 3; ++k) mean[k] += (*rays_[r].color)[k] / static_cast<double>(roots.size());
        }
        std::string pad(indent, ' '), out = pad + "{\"label\": " + json_string(label);
        if (has_pixel) out += ", \"pixel\": [" + std::to_string(x) + ", " + std::to_string(y) + "]";
        out += ", \"color\": " + vec(pixel_color_ ? *pixel_color_ : mean) + ",\n" + pad + " \"samples\": [\n";
        for (size_t i = 0; i < roots.size(); ++i) out += tree(roots[i], indent + 2) + (i + 1 < roots.size() ? ",\n" : "\n");
        return out + pad + " ]}";
    }

private:
    std::vector<RayRecord> rays_;
    std::optional<Rgb> pixel_color_;

    std::string path(int ray) const {
        std::vector<std::string> parts;
        while (rays_[ray].parent >= 0) { parts.push_back(rays_[ray].kind); ray = rays_[ray].parent; }
        int sample = 0;
        for (int i = 0; i < ray; ++i) if (rays_[i].parent < 0) ++sample;
        std::string out = "probe " + label + ", ray s" + std::to_string(sample);
        for (auto it = parts.rbegin(); it != parts.rend(); ++it) out += "/" + *it;
        return out;
    }
    RayRecord& get(int ray, const std::string& what) {
        if (ray < 0 || ray >= static_cast<int>(rays_.size()))
            throw Error("probe " + label + ": " + what + ": " + std::to_string(ray) + " is not a ray id of this probe");
        return rays_[ray];
    }
    Hit& hit_of(int ray, const std::string& what) {
        RayRecord& r = get(ray, what);
        if (!r.hit) throw Error(path(ray) + ": " + what + " belongs to a hit; record the hit first");
        return *r.hit;
    }
    static double finite(double v, const std::string& what) {
        if (!std::isfinite(v))
            throw Error(what + " is not finite (NaN or infinity); JSON has no NaN or infinity: find where it comes from "
                               "(a division by zero, a square root of a negative number, a ray that hit nothing)");
        return v;
    }
    static double at_least(double v, const std::string& what, double low) {
        finite(v, what);
        if (v < low) throw Error(what + " must be >= " + format_double(low) + ", got " + format_double(v));
        return v;
    }
    static Vec3 vector(const Vec3& v, const std::string& what, bool unit = false) {
        for (size_t k = 0; k < 3; ++k) finite(v[k], what + "[" + std::to_string(k) + "]");
        if (unit) {
            double length = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            if (std::fabs(length - 1) > UNIT_TOLERANCE)
                throw Error(what + " must be a unit vector, got length " + format_double(length) + ": normalize it");
        }
        return v;
    }
    static Rgb colour(const Rgb& c, const std::string& what) {
        for (size_t k = 0; k < 3; ++k) at_least(c[k], what + "[" + std::to_string(k) + "]", 0);
        return c;
    }
    static std::string name(const std::string& text, const std::string& what) {
        if (text.empty()) throw Error(what + " must be a non-empty string (a prim path such as /World/Ball)");
        return text;
    }
    static std::string vec(const Vec3& v) {
        return "[" + format_double(v[0]) + ", " + format_double(v[1]) + ", " + format_double(v[2]) + "]";
    }
    static std::string num(double v) { return format_double(v); }

    std::string material_json(const Material& m) const {
        std::string out = "{\"name\": " + json_string(m.name) + ", \"diffuse_color\": " + vec(m.diffuse_color) +
                          ", \"ka\": " + num(m.ka) + ", \"kd\": " + num(m.kd) + ", \"ks\": " + num(m.ks) +
                          ", \"specular_exponent\": " + num(m.specular_exponent) + ", \"kr\": " + num(m.kr) +
                          ", \"kt\": " + num(m.kt) + ", \"ior\": " + num(m.ior) + ", \"fresnel\": " + json_string(m.fresnel) +
                          ", \"textured\": [";
        for (size_t i = 0; i < m.textures.size(); ++i) out += (i ? ", " : "") + json_string(m.textures[i].input);
        return out + "]}";
    }

    std::string tree(int id, int indent) const {
        const RayRecord& r = rays_[id];
        std::string where = path(id), pad(indent, ' ');
        if (!r.color) throw Error(where + ": has no colour; call color() for every ray");
        if (r.hit && !r.hit->local) throw Error(where + ": its hit has no local colour; call local()");
        if (!r.hit && !r.children.empty()) throw Error(where + ": escaped (no hit) but has children");
        std::string out = pad + "{\"kind\": " + json_string(r.kind) + ", \"depth\": " + std::to_string(r.depth) +
                          ", \"origin\": " + vec(r.origin) + ", \"direction\": " + vec(r.direction) +
                          ", \"weight\": " + num(r.weight) + ", \"color\": " + vec(*r.color) + ",\n" + pad + " \"hit\": ";
        if (!r.hit) {
            out += "null";
        } else {
            const Hit& h = *r.hit;
            out += "{\"t\": " + num(h.t) + ", \"prim\": " + json_string(h.prim) + ", \"point\": " + vec(h.point) +
                   ", \"normal\": " + vec(h.normal) + ", \"entering\": " + (h.entering ? "true" : "false") +
                   ", \"local\": " + vec(*h.local);
            if (h.fresnel)
                out += ", \"fresnel\": " + num(*h.fresnel) + ", \"total_internal_reflection\": " +
                       (h.total_internal_reflection ? "true" : "false");
            if (h.material) out += ",\n" + pad + "  \"material\": " + material_json(*h.material);
            if (h.has_csg) {
                out += ",\n" + pad + "  \"csg\": {\"solid\": " + json_string(h.csg_solid) + ", \"operand\": " + json_string(h.csg_operand) +
                       ", \"operands\": [";
                for (size_t i = 0; i < h.csg_operands.size(); ++i) {
                    const auto& o = h.csg_operands[i];
                    out += std::string(i ? ", " : "") + "{\"prim\": " + json_string(o.prim) + ", \"span\": " +
                           (o.span ? "[" + num((*o.span)[0]) + ", " + num((*o.span)[1]) + "]" : std::string("null")) + "}";
                }
                out += "], \"spans\": [";
                for (size_t i = 0; i < h.csg_spans.size(); ++i)
                    out += std::string(i ? ", " : "") + "[" + num(h.csg_spans[i][0]) + ", " + num(h.csg_spans[i][1]) + "]";
                out += "]}";
            }
            out += ",\n" + pad + "  \"shadows\": [";
            for (size_t i = 0; i < h.shadows.size(); ++i) {
                const Shadow& s = h.shadows[i];
                out += std::string(i ? "," : "") + "\n" + pad + "   {\"light\": " + json_string(s.light);
                if (s.origin) out += ", \"origin\": " + vec(*s.origin);
                out += ", \"direction\": " + vec(s.direction) + ", \"length\": " + (s.length ? num(*s.length) : std::string("null")) +
                       ", \"transmittance\": " + num(s.transmittance) + ", \"blocked_by\": " +
                       (s.blocked_by.empty() ? std::string("null")
                                             : "{\"prim\": " + json_string(s.blocked_by) + ", \"t\": " + num(s.blocked_t) + "}") +
                       "}";
            }
            out += "]}";
        }
        std::vector<int> children = r.children;  // reflected before refracted
        std::stable_sort(children.begin(), children.end(), [this](int a, int b) { return rays_[a].kind < rays_[b].kind; });
        out += ",\n" + pad + " \"children\": [";
        for (size_t i = 0; i < children.size(); ++i) out += "\n" + tree(children[i], indent + 2) + (i + 1 < children.size() ? "," : "");
        return out + (children.empty() ? "" : "\n" + pad + " ") + "]}";
    }
};

// A ray-tree snapshot (format whitted-ray-tree, version 1): probes, written as one JSON file.
class Snapshot {
public:
    std::string generator;
    explicit Snapshot(std::string generator_name = "") : generator(std::move(generator_name)) {}

    // A new probe of pixel (x, y) (column x from the left, row y from the top), labelled px<x>_<y>.
    Probe& probe(int x, int y) {
        if (x < 0 || y < 0) throw Error("a probe pixel is two whole numbers >= 0");
        probes_.emplace_back();
        Probe& p = probes_.back();
        p.label = "px" + std::to_string(x) + "_" + std::to_string(y);
        p.has_pixel = true;
        p.x = x;
        p.y = y;
        return p;
    }
    // A new probe of rays of your choosing (no pixel), named label.
    Probe& ray_probe(const std::string& label) {
        if (label.empty()) throw Error("a probe's label must be a non-empty string");
        probes_.emplace_back();
        probes_.back().label = label;
        return probes_.back();
    }
    std::string dumps() const {
        std::string out = "{\"format\": " + json_string(TREE_FORMAT) + ", \"version\": " + std::to_string(TREE_VERSION);
        if (!generator.empty()) out += ", \"generator\": " + json_string(generator);
        out += ",\n \"probes\": [\n";
        size_t i = 0;
        for (const Probe& p : probes_) out += p.to_json(2) + (++i < probes_.size() ? ",\n" : "\n");
        return out + " ]}\n";
    }
    void write(const std::string& path) const {
        std::string text = dumps();  // first: an unfinished tree throws before the file is touched
        std::ofstream out(path, std::ios::binary);
        out << text;
        if (!out) throw Error(path + ": cannot be written");
    }

private:
    std::deque<Probe> probes_;  // a deque: the Probe& references handed out stay valid
};

}  // namespace whitted_kit
