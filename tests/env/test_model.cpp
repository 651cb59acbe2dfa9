// Model builder, legacy inertia and shifts: compiled mjModel arrays checked against the
// fact sheet, the unshifted model, and (when ../shared is present) Gym's and OTDF's assets.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "otdf/env/env.hpp"

namespace env_test_model {

namespace fs = std::filesystem;
using namespace otdf::env;

namespace {

const fs::path shared_dir = OTDF_SHARED_DEFAULT;

struct Array {
  const char* name;
  const double* p;
  int n;
};

// The physically relevant arrays of a model, by name.
std::vector<Array> arrays(const mjModel* m) {
  return {{"body_mass", m->body_mass, m->nbody},
          {"body_inertia", m->body_inertia, 3 * m->nbody},
          {"body_ipos", m->body_ipos, 3 * m->nbody},
          {"body_iquat", m->body_iquat, 4 * m->nbody},
          {"body_pos", m->body_pos, 3 * m->nbody},
          {"body_quat", m->body_quat, 4 * m->nbody},
          {"geom_size", m->geom_size, 3 * m->ngeom},
          {"geom_pos", m->geom_pos, 3 * m->ngeom},
          {"geom_quat", m->geom_quat, 4 * m->ngeom},
          {"geom_friction", m->geom_friction, 3 * m->ngeom},
          {"geom_margin", m->geom_margin, m->ngeom},
          {"geom_solimp", m->geom_solimp, mjNIMP * m->ngeom},
          {"geom_solref", m->geom_solref, mjNREF * m->ngeom},
          {"jnt_range", m->jnt_range, 2 * m->njnt},
          {"jnt_pos", m->jnt_pos, 3 * m->njnt},
          {"jnt_axis", m->jnt_axis, 3 * m->njnt},
          {"jnt_stiffness", m->jnt_stiffness, m->njnt},
          {"jnt_solref", m->jnt_solref, mjNREF * m->njnt},
          {"jnt_solimp", m->jnt_solimp, mjNIMP * m->njnt},
          {"qpos0", m->qpos0, m->nq},
          {"dof_damping", m->dof_damping, m->nv},
          {"dof_armature", m->dof_armature, m->nv},
          {"dof_invweight0", m->dof_invweight0, m->nv},
          {"body_subtreemass", m->body_subtreemass, m->nbody},
          {"actuator_gear", m->actuator_gear, 6 * m->nu},
          {"actuator_ctrlrange", m->actuator_ctrlrange, 2 * m->nu},
          {"gravity", m->opt.gravity, 3},
          {"timestep", &m->opt.timestep, 1}};
}

// Names of the arrays that differ by more than tol (relative to max(1, |x|)); models must
// have the same sizes.
std::set<std::string> differing(const mjModel* a, const mjModel* b, double tol = 1e-12) {
  REQUIRE(a->nq == b->nq);
  REQUIRE(a->nv == b->nv);
  REQUIRE(a->nbody == b->nbody);
  REQUIRE(a->ngeom == b->ngeom);
  REQUIRE(a->njnt == b->njnt);
  REQUIRE(a->nu == b->nu);
  std::set<std::string> out;
  const auto xa = arrays(a), xb = arrays(b);
  for (std::size_t k = 0; k < xa.size(); ++k)
    for (int i = 0; i < xa[k].n; ++i)
      if (std::abs(xa[k].p[i] - xb[k].p[i]) > tol * std::max(1.0, std::abs(xb[k].p[i]))) out.insert(xa[k].name);
  for (int i = 0; i < a->ngeom; ++i)
    if (a->geom_type[i] != b->geom_type[i] || a->geom_condim[i] != b->geom_condim[i] ||
        a->geom_contype[i] != b->geom_contype[i] || a->geom_conaffinity[i] != b->geom_conaffinity[i])
      out.insert("geom_flags");
  for (int i = 0; i < a->njnt; ++i)
    if (a->jnt_type[i] != b->jnt_type[i] || a->jnt_limited[i] != b->jnt_limited[i]) out.insert("jnt_flags");
  for (int i = 0; i < a->nu; ++i)
    if (a->actuator_trnid[2 * i] != b->actuator_trnid[2 * i] || a->actuator_ctrllimited[i] != b->actuator_ctrllimited[i])
      out.insert("actuator_flags");
  if (a->opt.integrator != b->opt.integrator) out.insert("integrator");
  return out;
}

std::string join(const std::set<std::string>& s) {
  std::string r;
  for (const auto& x : s) r += (r.empty() ? "" : ",") + x;
  return r;
}

ModelPtr model(Robot r, const std::string& shift = "none", Inertia rule = Inertia::legacy) {
  return build_model(robot_description(r, {named_shift(r, shift)}), rule);
}

double total_mass(const mjModel* m) {
  double s = 0;
  for (int b = 1; b < m->nbody; ++b) s += m->body_mass[b];
  return s;
}

const char* reference_file(Robot r, const std::string& shift) {
  static const char* files[4][3] = {{"half_cheetah.xml", "halfcheetah_morph.xml", "halfcheetah_gravity.xml"},
                                    {"hopper.xml", "hopper_morph.xml", "hopper_gravity.xml"},
                                    {"walker2d.xml", "walker_morph.xml", "walker_gravity.xml"},
                                    {"ant.xml", "ant_morph.xml", "ant_gravity.xml"}};
  const int s = shift == "none" ? 0 : shift == "morph" ? 1 : 2;
  return files[static_cast<int>(r)][s];
}

}  // namespace

TEST_CASE("builder: every robot compiles with the Gym layout") {
  for (Robot r : all_robots) {
    CAPTURE(std::string(robot_name(r)));
    const auto m = model(r);
    const auto& spec = robot_spec(r);
    CHECK(m->nu == spec.act_dim);
    CHECK(m->nq - spec.qpos_skip + m->nv + spec.contact_dims == spec.obs_dim);
    CHECK(m->opt.timestep * spec.frame_skip == doctest::Approx(r == Robot::halfcheetah || r == Robot::ant ? 0.05 : 0.008));
    for (int i = 0; i < m->nu; ++i) {
      CHECK(m->actuator_ctrlrange[2 * i] == -1.0);
      CHECK(m->actuator_ctrlrange[2 * i + 1] == 1.0);
    }
  }
  // Ant: action order differs from joint order (a[0] -> hip_4, a[2] -> hip_1).
  const auto ant = model(Robot::ant);
  CHECK(ant->actuator_trnid[0] == mj_name2id(ant.get(), mjOBJ_JOINT, "hip_4"));
  CHECK(ant->actuator_trnid[2 * 2] == mj_name2id(ant.get(), mjOBJ_JOINT, "hip_1"));
  CHECK(ant->nbody == 14);  // 14 x 6 = 84 contact-force dims
}

TEST_CASE("builder: exact-inertia output equals Gym's and OTDF's assets compiled by MuJoCo") {
  const fs::path dir = shared_dir / "reference/mujoco/loadable";
  if (!fs::is_directory(dir)) {
    MESSAGE("skipped: " << dir.string() << " is absent");
    return;
  }
  for (Robot r : all_robots)
    for (const char* shift : {"none", "morph", "gravity"}) {
      CAPTURE(std::string(robot_name(r)));
      CAPTURE(std::string(shift));
      char err[1000] = {0};
      const std::string path = (dir / reference_file(r, shift)).string();
      mjModel* ref = mj_loadXML(path.c_str(), nullptr, err, sizeof err);
      REQUIRE_MESSAGE(ref != nullptr, err);
      const auto mine = model(r, shift, Inertia::exact);
      CHECK_MESSAGE(differing(mine.get(), ref, 1e-12).empty(), join(differing(mine.get(), ref, 1e-12)));
      mj_deleteModel(ref);
    }
}

TEST_CASE("legacy inertia: the masses of mujoco.md §3.1 and §4b") {
  const auto hopper = model(Robot::hopper);
  CHECK(hopper->body_mass[1] == doctest::Approx(3.53429).epsilon(1e-5));
  CHECK(total_mass(hopper.get()) == doctest::Approx(15.265).epsilon(1e-4));
  CHECK(total_mass(model(Robot::hopper, "none", Inertia::exact).get()) == doctest::Approx(15.820).epsilon(1e-4));
  CHECK(total_mass(model(Robot::walker2d).get()) == doctest::Approx(22.698).epsilon(1e-4));
  CHECK(total_mass(model(Robot::walker2d, "none", Inertia::exact).get()) == doctest::Approx(23.677).epsilon(1e-4));
  CHECK(total_mass(model(Robot::ant).get()) == doctest::Approx(0.879).epsilon(1e-3));
  CHECK(total_mass(model(Robot::ant, "none", Inertia::exact).get()) == doctest::Approx(0.911).epsilon(1e-3));

  const auto hc = model(Robot::halfcheetah);
  const auto hc_exact = model(Robot::halfcheetah, "none", Inertia::exact);
  CHECK(total_mass(hc.get()) == doctest::Approx(14.0).epsilon(1e-12));  // settotalmass
  CHECK(hc->body_mass[1] == doctest::Approx(6.360).epsilon(1e-3));
  CHECK(hc_exact->body_mass[1] == doctest::Approx(6.250).epsilon(1e-3));
  const double hc_morph[] = {8.447, 0.280, 1.484, 1.129, 0.280, 1.252, 1.129};
  const auto morph = model(Robot::halfcheetah, "morph");
  for (int b = 1; b < 8; ++b) CHECK(morph->body_mass[b] == doctest::Approx(hc_morph[b - 1]).epsilon(2e-3));
  CHECK(model(Robot::hopper, "morph")->body_mass[1] == doctest::Approx(25.771).epsilon(1e-4));
  const auto ant_morph = model(Robot::ant, "morph");
  for (const char* foot : {"foot_1", "foot_2"})
    CHECK(ant_morph->body_mass[mj_name2id(ant_morph.get(), mjOBJ_BODY, foot)] == doctest::Approx(0.0223).epsilon(3e-3));
  CHECK(ant_morph->body_mass[mj_name2id(ant_morph.get(), mjOBJ_BODY, "foot_3")] == doctest::Approx(0.0649).epsilon(3e-3));
  // derived constants follow the new masses
  CHECK(hopper->body_subtreemass[1] == doctest::Approx(total_mass(hopper.get())).epsilon(1e-12));
}

TEST_CASE("legacy inertia: recomputing with the exact rule reproduces MuJoCo's compiler") {
  for (Robot r : all_robots)
    for (const char* shift : {"none", "morph"}) {
      CAPTURE(std::string(robot_name(r)));
      CAPTURE(std::string(shift));
      const auto compiled = compile_mjcf(to_mjcf(robot_description(r, {named_shift(r, shift)})));
      mjModel* m = mj_copyModel(nullptr, compiled.get());
      recompute_body_inertia(m, Inertia::exact);
      for (int b = 1; b < m->nbody; ++b) {
        CHECK(m->body_mass[b] == doctest::Approx(compiled->body_mass[b]).epsilon(1e-9));
        for (int k = 0; k < 3; ++k) {
          CHECK(std::abs(m->body_ipos[3 * b + k] - compiled->body_ipos[3 * b + k]) < 1e-9);
          CHECK(m->body_inertia[3 * b + k] == doctest::Approx(compiled->body_inertia[3 * b + k]).epsilon(1e-9));
        }
      }
      mj_deleteModel(m);
    }
}

TEST_CASE("shifts: kinematic changes exactly the official joint ranges") {
  struct Case {
    Robot r;
    std::vector<std::pair<const char*, std::array<double, 2>>> scales;
  };
  const Case cases[] = {{Robot::halfcheetah, {{"bthigh", {0.01, 0.01}}}},
                        {Robot::hopper, {{"thigh_joint", {0.001, 1.0}}, {"foot_joint", {0.4, 0.4}}}},
                        {Robot::walker2d, {{"foot_joint", {0.01, 0.01}}}},
                        {Robot::ant, {{"hip_1", {0.01, 0.01}}, {"hip_2", {0.01, 0.01}}}}};
  for (const auto& c : cases) {
    CAPTURE(robot_name(c.r));
    const auto base = model(c.r), shifted = model(c.r, "kinematic");
    CHECK(join(differing(shifted.get(), base.get())) == "jnt_range");
    std::set<int> touched;
    for (const auto& [joint, s] : c.scales) {
      const int j = mj_name2id(base.get(), mjOBJ_JOINT, joint);
      REQUIRE(j >= 0);
      touched.insert(j);
      for (int side = 0; side < 2; ++side)
        CHECK(shifted->jnt_range[2 * j + side] == doctest::Approx(base->jnt_range[2 * j + side] * s[side]).epsilon(1e-14));
    }
    for (int j = 0; j < base->njnt; ++j)
      if (!touched.count(j))
        for (int side = 0; side < 2; ++side) CHECK(shifted->jnt_range[2 * j + side] == base->jnt_range[2 * j + side]);
  }
  // the shifted ranges of mujoco.md §4a
  const auto hc = model(Robot::halfcheetah, "kinematic");
  CHECK(hc->jnt_range[2 * 3] == doctest::Approx(-0.0052));
  CHECK(hc->jnt_range[2 * 3 + 1] == doctest::Approx(0.0105));
  CHECK(model(Robot::hopper, "kinematic")->jnt_range[2 * 3] == doctest::Approx(-0.0026180).epsilon(1e-4));
}

TEST_CASE("shifts: gravity halves g and nothing else; morph leaves joints, actuators and options alone") {
  for (Robot r : all_robots) {
    CAPTURE(std::string(robot_name(r)));
    const auto base = model(r);
    const auto grav = model(r, "gravity");
    CHECK(join(differing(grav.get(), base.get())) == "gravity");
    CHECK(grav->opt.gravity[2] == -4.905);

    const auto morph = model(r, "morph");
    const auto diff = differing(morph.get(), base.get());
    for (const char* same : {"jnt_range", "jnt_axis", "jnt_stiffness", "dof_damping", "dof_armature", "actuator_gear",
                             "actuator_ctrlrange", "gravity", "timestep", "geom_friction", "qpos0", "integrator"})
      CHECK_MESSAGE(!diff.count(same), same);
    CHECK(diff.count("body_mass"));
  }
  // Walker2d morph: only the right leg (thigh, leg, foot) changes.
  const auto base = model(Robot::walker2d), morph = model(Robot::walker2d, "morph");
  for (const char* body : {"thigh", "leg", "foot", "thigh_left", "leg_left", "foot_left", "torso"}) {
    const int b = mj_name2id(base.get(), mjOBJ_BODY, body);
    const bool right = std::string(body) == "thigh" || std::string(body) == "leg" || std::string(body) == "foot";
    CAPTURE(body);
    if (right)
      CHECK(std::abs(morph->body_ipos[3 * b + 2] - base->body_ipos[3 * b + 2]) > 1e-3);
    else
      CHECK(morph->body_mass[b] == base->body_mass[b]);
  }
  const int leg_joint = mj_name2id(morph.get(), mjOBJ_JOINT, "leg_joint");
  CHECK(morph->jnt_pos[3 * leg_joint + 2] != base->jnt_pos[3 * leg_joint + 2]);
}

TEST_CASE("shifts: generic scalings compose and change only their target") {
  const Robot r = Robot::hopper;
  const auto base = model(r);
  const auto desc = robot_description(r, {shift::friction_scale("foot", 2.0) + shift::damping_scale("leg_joint", 3.0),
                                          shift::body_mass_scale("thigh", 1.5), shift::gravity_scale(2.0)});
  const auto m = build_model(desc);
  CHECK(join(differing(m.get(), base.get())) ==
        "body_inertia,body_mass,body_subtreemass,dof_damping,dof_invweight0,geom_friction,gravity");
  const int foot_geom = mj_name2id(m.get(), mjOBJ_GEOM, "foot_geom");
  for (int k = 0; k < 3; ++k) CHECK(m->geom_friction[3 * foot_geom + k] == doctest::Approx(2 * base->geom_friction[3 * foot_geom + k]));
  const int thigh_geom = mj_name2id(m.get(), mjOBJ_GEOM, "thigh_geom");
  CHECK(m->geom_friction[3 * thigh_geom] == base->geom_friction[3 * thigh_geom]);
  const int leg = mj_name2id(m.get(), mjOBJ_JOINT, "leg_joint");
  CHECK(m->dof_damping[m->jnt_dofadr[leg]] == doctest::Approx(3.0));  // default damping 1
  const int thigh = mj_name2id(m.get(), mjOBJ_BODY, "thigh");
  CHECK(m->body_mass[thigh] == doctest::Approx(1.5 * base->body_mass[thigh]));
  CHECK(m->body_mass[thigh + 1] == base->body_mass[thigh + 1]);
  CHECK(m->opt.gravity[2] == doctest::Approx(-19.62));

  // Walker2d partial friction "0.9" keeps the default class's torsional/rolling terms.
  const auto w = model(Robot::walker2d);
  const int wf = mj_name2id(w.get(), mjOBJ_GEOM, "foot_left_geom");
  CHECK(w->geom_friction[3 * wf] == 1.9);
  CHECK(w->geom_friction[3 * wf + 1] == 0.1);

  // all-joints damping and all-bodies friction
  const auto all = build_model(robot_description(r, {shift::damping_scale("*", 2.0), shift::friction_scale("*", 0.5)}));
  for (int i = 0; i < all->nv; ++i) CHECK(all->dof_damping[i] == doctest::Approx(2 * base->dof_damping[i]));
  CHECK(all->geom_friction[3 * foot_geom] == doctest::Approx(1.0));
}

TEST_CASE("shifts and robots: unknown names are clear errors") {
  CHECK_THROWS_WITH_AS(robot_from_name("cheetah"), doctest::Contains("unknown robot 'cheetah'"), otdf::InvalidArgument);
  CHECK_THROWS_WITH_AS(named_shift(Robot::ant, "wind"), doctest::Contains("unknown shift 'wind' for robot 'ant'"),
                       otdf::InvalidArgument);
  CHECK_THROWS_WITH_AS(robot_description(Robot::hopper, {shift::body_mass_scale("tail", 2.0)}),
                       doctest::Contains("robot 'hopper' has no body named 'tail'"), otdf::InvalidArgument);
  CHECK_THROWS_WITH_AS(robot_description(Robot::walker2d, {shift::joint_range_scale("knee", 0.5)}),
                       doctest::Contains("robot 'walker2d' has no joint named 'knee'"), otdf::InvalidArgument);
  CHECK_THROWS_WITH_AS(robot_description(Robot::halfcheetah, {shift::joint_range_scale("rootx", 0.5)}),
                       doctest::Contains("no range"), otdf::InvalidArgument);
  CHECK_THROWS_AS(compile_mjcf("<mujoco><worldbody><geom type='nonsense'/></worldbody></mujoco>"), otdf::Error);
}

}  // namespace env_test_model
