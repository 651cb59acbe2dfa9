#pragma once
// Typed MuJoCo model description -> MJCF text -> mjModel (compiled from memory through
// MuJoCo's virtual file system). Only physically relevant elements are described (no
// lights, cameras, textures). Unset optional attributes are simply not emitted, so MJCF's
// own default rules (the <default> section, then MuJoCo's built-ins) apply.
#include <mujoco/mujoco.h>

#include <array>
#include <cmath>
#include <cstring>
#include <functional>
#include <memory>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "otdf/core/error.hpp"

namespace otdf::env {

using Vec3 = std::array<double, 3>;

enum class GeomType { plane, sphere, capsule, box, cylinder };
enum class JointType { free, slide, hinge };
enum class Integrator { euler, rk4 };

// How body inertias are computed from capsule geoms (mujoco.md §3.1).
//   legacy: MuJoCo < 2.1.2 (capsule = cylinder of length 2h + r): reproduces D4RL/OTDF data.
//   exact:  MuJoCo 2.2.2's own exact capsule inertia.
enum class Inertia { legacy, exact };

struct GeomDesc {
  std::string name;
  std::optional<GeomType> type;
  std::vector<double> size;
  std::optional<std::array<double, 6>> fromto;
  std::optional<Vec3> pos;
  std::optional<std::array<double, 4>> axisangle;
  std::vector<double> friction;  // may be partial: missing entries come from the defaults
  std::optional<int> condim, contype, conaffinity;
  std::optional<double> density, margin;
  std::vector<double> solimp, solref;
};

struct JointDesc {
  std::string name;
  std::optional<JointType> type;
  std::optional<Vec3> axis, pos;
  std::optional<std::array<double, 2>> range;
  std::optional<bool> limited;
  std::optional<double> armature, damping, stiffness, ref, margin;
  std::vector<double> solimplimit, solreflimit;
};

struct MotorDesc {
  std::string name;
  std::string joint;
  std::optional<double> gear;
  std::optional<bool> ctrllimited;
  std::optional<std::array<double, 2>> ctrlrange;
};

struct BodyDesc {
  std::string name;  // empty = unnamed
  Vec3 pos{0, 0, 0};
  std::vector<JointDesc> joints;
  std::vector<GeomDesc> geoms;
  std::vector<BodyDesc> children;
  // Applied to the compiled body (mass and inertia) after the inertia rule and settotalmass,
  // so it really scales this body's mass by this factor.
  double mass_scale = 1.0;
};

struct CompilerDesc {
  bool angle_degree = true;
  bool coordinate_global = false;
  std::optional<double> settotalmass;
};

struct OptionDesc {
  double timestep = 0.002;
  Vec3 gravity{0, 0, -9.81};
  Integrator integrator = Integrator::euler;
};

struct DefaultsDesc {
  JointDesc joint;
  GeomDesc geom;
  MotorDesc motor;
};

struct ModelDesc {
  std::string name;
  CompilerDesc compiler;
  OptionDesc option;
  DefaultsDesc defaults;
  std::vector<GeomDesc> world_geoms;
  std::vector<BodyDesc> bodies;
  std::vector<MotorDesc> motors;

  // Lookups by name; unknown names throw InvalidArgument naming the name and the model.
  BodyDesc& body(const std::string& n) { return find_named<BodyDesc>(n, "body", [](auto& b, auto& f) { visit_bodies_(b, f); }); }
  JointDesc& joint(const std::string& n) {
    return find_named<JointDesc>(n, "joint", [](auto& bs, auto& f) { visit_bodies_(bs, [&](BodyDesc& b) { for (auto& j : b.joints) f(j); }); });
  }
  GeomDesc& geom(const std::string& n) {
    return find_named<GeomDesc>(n, "geom", [](auto& bs, auto& f) { visit_bodies_(bs, [&](BodyDesc& b) { for (auto& g : b.geoms) f(g); }); });
  }

  // Calls f(BodyDesc&) for every body, parents before children.
  template <class F>
  void for_each_body(F&& f) { visit_bodies_(bodies, f); }

 private:
  template <class F>
  static void visit_bodies_(std::vector<BodyDesc>& bs, F&& f) {
    for (auto& b : bs) {
      f(b);
      visit_bodies_(b.children, f);
    }
  }
  template <class T, class Visit>
  T& find_named(const std::string& n, const char* kind, Visit visit) {
    T* hit = nullptr;
    std::string known;
    auto f = [&](T& x) {
      if (x.name.empty()) return;
      if (x.name == n) hit = &x;
      known += (known.empty() ? "" : ", ") + x.name;
    };
    visit(bodies, f);
    if (!hit)
      throw InvalidArgument("robot '" + name + "' has no " + kind + " named '" + n + "' (its " + kind +
                            "s: " + known + ")");
    return *hit;
  }
};

// ---- MJCF emission -----------------------------------------------------------------------
namespace detail {

class XmlWriter {
 public:
  XmlWriter() { os_.precision(17); }
  template <class T>
  void attr(const char* key, const std::optional<T>& v) {
    if (v) attr(key, *v);
  }
  void attr(const char* key, const std::string& v) {
    if (!v.empty()) os_ << ' ' << key << "=\"" << v << '"';
  }
  void attr(const char* key, const char* v) { os_ << ' ' << key << "=\"" << v << '"'; }
  void attr(const char* key, double v) { os_ << ' ' << key << "=\"" << v << '"'; }
  void attr(const char* key, int v) { os_ << ' ' << key << "=\"" << v << '"'; }
  void attr(const char* key, bool v) { attr(key, v ? "true" : "false"); }
  template <std::size_t N>
  void attr(const char* key, const std::array<double, N>& v) { list(key, v.data(), N); }
  void attr(const char* key, const std::vector<double>& v) {
    if (!v.empty()) list(key, v.data(), v.size());
  }
  void attr(const char* key, GeomType t) {
    static constexpr const char* names[] = {"plane", "sphere", "capsule", "box", "cylinder"};
    attr(key, names[static_cast<int>(t)]);
  }
  void attr(const char* key, JointType t) {
    static constexpr const char* names[] = {"free", "slide", "hinge"};
    attr(key, names[static_cast<int>(t)]);
  }
  void open(const char* tag) { indent(); os_ << '<' << tag; ++depth_; }
  void end_open() { os_ << ">\n"; }
  void end_empty() { os_ << "/>\n"; --depth_; }
  void close(const char* tag) { --depth_; indent(); os_ << "</" << tag << ">\n"; }
  std::string str() const { return os_.str(); }

 private:
  void list(const char* key, const double* v, std::size_t n) {
    os_ << ' ' << key << "=\"";
    for (std::size_t i = 0; i < n; ++i) os_ << (i ? " " : "") << v[i];
    os_ << '"';
  }
  void indent() { for (int i = 0; i < depth_; ++i) os_ << "  "; }
  std::ostringstream os_;
  int depth_ = 0;
};

inline void write_attrs(XmlWriter& w, const GeomDesc& g) {
  w.attr("name", g.name);
  w.attr("type", g.type);
  w.attr("size", g.size);
  w.attr("fromto", g.fromto);
  w.attr("pos", g.pos);
  w.attr("axisangle", g.axisangle);
  w.attr("friction", g.friction);
  w.attr("condim", g.condim);
  w.attr("contype", g.contype);
  w.attr("conaffinity", g.conaffinity);
  w.attr("density", g.density);
  w.attr("margin", g.margin);
  w.attr("solimp", g.solimp);
  w.attr("solref", g.solref);
}

inline void write_attrs(XmlWriter& w, const JointDesc& j) {
  w.attr("name", j.name);
  w.attr("type", j.type);
  w.attr("axis", j.axis);
  w.attr("pos", j.pos);
  w.attr("range", j.range);
  w.attr("limited", j.limited);
  w.attr("armature", j.armature);
  w.attr("damping", j.damping);
  w.attr("stiffness", j.stiffness);
  w.attr("ref", j.ref);
  w.attr("margin", j.margin);
  w.attr("solimplimit", j.solimplimit);
  w.attr("solreflimit", j.solreflimit);
}

inline void write_attrs(XmlWriter& w, const MotorDesc& a) {
  w.attr("name", a.name);
  w.attr("joint", a.joint);
  w.attr("gear", a.gear);
  w.attr("ctrllimited", a.ctrllimited);
  w.attr("ctrlrange", a.ctrlrange);
}

template <class T>
void write_element(XmlWriter& w, const char* tag, const T& x) {
  w.open(tag);
  write_attrs(w, x);
  w.end_empty();
}

inline void write_body(XmlWriter& w, const BodyDesc& b) {
  w.open("body");
  w.attr("name", b.name);
  w.attr("pos", b.pos);
  w.end_open();
  for (const auto& j : b.joints) write_element(w, "joint", j);
  for (const auto& g : b.geoms) write_element(w, "geom", g);
  for (const auto& c : b.children) write_body(w, c);
  w.close("body");
}

}  // namespace detail

// The MJCF text of a description.
inline std::string to_mjcf(const ModelDesc& desc) {
  detail::XmlWriter w;
  w.open("mujoco");
  w.attr("model", desc.name);
  w.end_open();

  w.open("compiler");
  w.attr("angle", desc.compiler.angle_degree ? "degree" : "radian");
  w.attr("coordinate", desc.compiler.coordinate_global ? "global" : "local");
  w.attr("inertiafromgeom", "true");
  w.attr("settotalmass", desc.compiler.settotalmass);
  w.end_empty();

  w.open("option");
  w.attr("timestep", desc.option.timestep);
  w.attr("gravity", desc.option.gravity);
  w.attr("integrator", desc.option.integrator == Integrator::rk4 ? "RK4" : "Euler");
  w.end_empty();

  w.open("default");
  w.end_open();
  detail::write_element(w, "joint", desc.defaults.joint);
  detail::write_element(w, "geom", desc.defaults.geom);
  detail::write_element(w, "motor", desc.defaults.motor);
  w.close("default");

  w.open("worldbody");
  w.end_open();
  for (const auto& g : desc.world_geoms) detail::write_element(w, "geom", g);
  for (const auto& b : desc.bodies) detail::write_body(w, b);
  w.close("worldbody");

  w.open("actuator");
  w.end_open();
  for (const auto& a : desc.motors) detail::write_element(w, "motor", a);
  w.close("actuator");
  w.close("mujoco");
  return w.str();
}

// ---- compilation -------------------------------------------------------------------------
using ModelPtr = std::shared_ptr<const mjModel>;

struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Compile MJCF text from memory (VFS); throws Error with MuJoCo's message.
inline std::shared_ptr<mjModel> compile_mjcf(const std::string& xml, const std::string& what = "model") {
  // mjVFS holds 2000 fixed-size file names (~2 MB): keep it off the stack.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* fname = "model.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), fname, static_cast<int>(xml.size())) != 0)
    throw Error(what + ": cannot create a MuJoCo VFS file");
  const int idx = mj_findFileVFS(vfs.get(), fname);
  std::memcpy(vfs->filedata[idx], xml.data(), xml.size());
  char err[1024] = {0};
  mjModel* m = mj_loadXML(fname, vfs.get(), err, sizeof err);
  mj_deleteVFS(vfs.get());
  if (!m) throw Error(what + ": MuJoCo cannot compile the generated MJCF: " + err);
  return {m, [](mjModel* p) { mj_deleteModel(p); }};
}

namespace detail {

// Volume and principal inertia (unit density, geom frame, axis = z) of one geom.
struct GeomMass {
  double volume;
  Vec3 inertia;
};

inline GeomMass geom_mass(int type, const mjtNum* size, Inertia rule) {
  constexpr double pi = std::numbers::pi;
  const double r = size[0];
  switch (type) {
    case mjGEOM_SPHERE: {
      const double v = 4.0 / 3.0 * pi * r * r * r;
      const double i = 0.4 * v * r * r;
      return {v, {i, i, i}};
    }
    case mjGEOM_CAPSULE: {
      const double h = size[1];
      if (rule == Inertia::legacy) {  // cylinder of length 2h + r (MuJoCo < 2.1.2)
        const double len = 2 * h + r;
        const double v = pi * r * r * len;
        const double ip = v * (3 * r * r + len * len) / 12.0;
        return {v, {ip, ip, v * r * r / 2.0}};
      }
      // exact capsule: cylinder + two hemispheres (MuJoCo >= 2.1.2 user_objects.cc)
      const double vc = pi * r * r * 2 * h;
      const double vs = 4.0 / 3.0 * pi * r * r * r;
      const double v = vc + vs;
      const double iz = vc * r * r / 2.0 + vs * 0.4 * r * r;
      const double ip = vc * (3 * r * r + 4 * h * h) / 12.0 +
                        vs * (0.4 * r * r + 0.75 * r * h + h * h) ;
      return {v, {ip, ip, iz}};
    }
    case mjGEOM_CYLINDER: {
      const double h = size[1];
      const double v = pi * r * r * 2 * h;
      const double ip = v * (3 * r * r + 4 * h * h) / 12.0;
      return {v, {ip, ip, v * r * r / 2.0}};
    }
    case mjGEOM_BOX: {
      const double a = size[0], b = size[1], c = size[2];
      const double v = 8 * a * b * c;
      return {v, {v * (b * b + c * c) / 3.0, v * (a * a + c * c) / 3.0, v * (a * a + b * b) / 3.0}};
    }
    default:
      throw Error("inertia: geom type " + std::to_string(type) + " is not supported");
  }
}

}  // namespace detail

// Recompute every body's mass, inertial frame and principal inertias from its geoms with
// the given capsule rule (mujoco.md §3.1). The density of each body is inferred from its
// compiled mass and the exact volumes, which also absorbs a settotalmass rescaling.
inline void recompute_body_inertia(mjModel* m, Inertia rule) {
  for (int b = 1; b < m->nbody; ++b) {
    std::vector<int> geoms;
    double v_exact = 0;
    for (int g = 0; g < m->ngeom; ++g)
      if (m->geom_bodyid[g] == b) {
        geoms.push_back(g);
        v_exact += detail::geom_mass(m->geom_type[g], m->geom_size + 3 * g, Inertia::exact).volume;
      }
    if (geoms.empty() || v_exact <= 0) continue;
    const double rho = m->body_mass[b] / v_exact;

    if (geoms.size() == 1) {  // inertial frame = geom frame
      const int g = geoms[0];
      const auto gm = detail::geom_mass(m->geom_type[g], m->geom_size + 3 * g, rule);
      m->body_mass[b] = rho * gm.volume;
      for (int k = 0; k < 3; ++k) {
        m->body_ipos[3 * b + k] = m->geom_pos[3 * g + k];
        m->body_inertia[3 * b + k] = rho * gm.inertia[k];
      }
      for (int k = 0; k < 4; ++k) m->body_iquat[4 * b + k] = m->geom_quat[4 * g + k];
      continue;
    }
    // several geoms: combine about the common COM (parallel axes), then diagonalize
    double mass = 0, com[3] = {0, 0, 0};
    std::vector<detail::GeomMass> gms;
    for (int g : geoms) {
      gms.push_back(detail::geom_mass(m->geom_type[g], m->geom_size + 3 * g, rule));
      const double mg = rho * gms.back().volume;
      mass += mg;
      for (int k = 0; k < 3; ++k) com[k] += mg * m->geom_pos[3 * g + k];
    }
    for (double& c : com) c /= mass;
    double full[9] = {0};
    for (std::size_t i = 0; i < geoms.size(); ++i) {
      const int g = geoms[i];
      const double mg = rho * gms[i].volume;
      double rot[9];
      mju_quat2Mat(rot, m->geom_quat + 4 * g);
      double d[3];
      for (int k = 0; k < 3; ++k) d[k] = m->geom_pos[3 * g + k] - com[k];
      const double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) {
          double s = 0;
          for (int k = 0; k < 3; ++k) s += rot[3 * r + k] * rho * gms[i].inertia[k] * rot[3 * c + k];
          full[3 * r + c] += s + mg * ((r == c ? dd : 0.0) - d[r] * d[c]);
        }
    }
    double eigval[3], eigvec[9], quat[4];
    mju_eig3(eigval, eigvec, quat, full);
    m->body_mass[b] = mass;
    for (int k = 0; k < 3; ++k) {
      m->body_ipos[3 * b + k] = com[k];
      m->body_inertia[3 * b + k] = eigval[k];
    }
    for (int k = 0; k < 4; ++k) m->body_iquat[4 * b + k] = quat[k];
  }
}

// Compile a description with the chosen inertia rule; the result is immutable and shared
// by every environment instance that simulates it.
inline ModelPtr build_model(const ModelDesc& desc, Inertia rule = Inertia::legacy) {
  auto m = compile_mjcf(to_mjcf(desc), desc.name);
  bool changed = false;
  if (rule == Inertia::legacy) {
    recompute_body_inertia(m.get(), Inertia::legacy);
    if (desc.compiler.settotalmass) mj_setTotalmass(m.get(), *desc.compiler.settotalmass);
    changed = true;
  }
  std::vector<std::pair<std::string, double>> scales;
  auto collect = [&](const auto& self, const std::vector<BodyDesc>& bs) -> void {
    for (const auto& b : bs) {
      if (b.mass_scale != 1.0) {
        if (b.name.empty()) throw InvalidArgument(desc.name + ": a mass-scaled body must be named");
        scales.emplace_back(b.name, b.mass_scale);
      }
      self(self, b.children);
    }
  };
  collect(collect, desc.bodies);
  for (const auto& [name, s] : scales) {
    const int b = mj_name2id(m.get(), mjOBJ_BODY, name.c_str());
    m->body_mass[b] *= s;
    for (int k = 0; k < 3; ++k) m->body_inertia[3 * b + k] *= s;
    changed = true;
  }
  if (changed) {  // derived constants (subtree masses, invweight0, actuator_acc0, ...)
    DataPtr d(mj_makeData(m.get()));
    mj_setConst(m.get(), d.get());
  }
  return m;
}

}  // namespace otdf::env
