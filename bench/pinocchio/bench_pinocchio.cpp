// Pinocchio 4.0.0's precompiled C++ kernels (libpinocchio_default.so of the PyPI wheel),
// called from C++, timed the way `cargo bench -p tompc-multibody` times ours (thread CPU
// time, our Panda URDF, the same 64 pseudo-random states from the same xorshift generator,
// cycled). Build and run with bench/pinocchio/run_cpp.sh (it says where the headers come from).
// The model is the one pin.buildModelFromUrdf makes of problems/assets/panda.urdf, handed over
// as plain numbers (run_cpp.sh writes them; the wheel ships neither the URDF-parser nor the
// model-serialisation headers) and rebuilt here with addJoint / appendBodyToJoint / addFrame,
// with the same joint types (RX/RY/RZ).
//
// Calls go through Eigen::Ref<const VectorXd> arguments, so they link to the library's
// explicit instantiations (extern templates, PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION) and run
// the wheel's machine code, not code compiled here. The "empty model" line times the same
// calls on a model without joints: that is the cost of the call itself (argument wrapping,
// the shared-library call, Pinocchio's argument checks), i.e. this harness's binding overhead.
#include <pinocchio/algorithm/aba-derivatives.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <fstream>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <ctime>
#include <functional>
#include <string>
#include <vector>

using Ref = Eigen::Ref<const Eigen::VectorXd>;
using pinocchio::Data;
using pinocchio::Model;

static double thread_ns() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e9 + ts.tv_nsec;
}

// the generator of multibody/benches/panda.rs
struct States {
  std::vector<Eigen::VectorXd> q, v, a;
};
static States states(int nv, int n) {
  uint64_t x = 0x9e3779b97f4a7c15ull;
  auto next = [&]() {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    return double(x >> 11) / double(1ull << 53) * 2.0 - 1.0;
  };
  States s;
  for (int k = 0; k < n; ++k) {
    Eigen::VectorXd q(nv), v(nv), a(nv);
    for (int i = 0; i < nv; ++i) q[i] = 2.0 * next();
    for (int i = 0; i < nv; ++i) v[i] = next();
    for (int i = 0; i < nv; ++i) a[i] = next();
    s.q.push_back(q);
    s.v.push_back(v);
    s.a.push_back(a);
  }
  return s;
}

struct Case {
  std::string name;
  std::function<void(int)> run;  // one call at state k
};

static std::vector<Case> cases(const Model& m, Data& d, const States& s, pinocchio::FrameIndex f,
                               Data::Matrix6x& J) {
  return {
      {"rnea", [&](int k) { pinocchio::rnea(m, d, Ref(s.q[k]), Ref(s.v[k]), Ref(s.a[k])); }},
      {"aba", [&](int k) { pinocchio::aba(m, d, Ref(s.q[k]), Ref(s.v[k]), Ref(s.a[k]), pinocchio::Convention::WORLD); }},
      {"crba", [&](int k) { pinocchio::crba(m, d, Ref(s.q[k]), pinocchio::Convention::WORLD); }},
      {"crba_local", [&](int k) { pinocchio::crba(m, d, Ref(s.q[k]), pinocchio::Convention::LOCAL); }},
      {"gravity", [&](int k) { pinocchio::computeGeneralizedGravity(m, d, Ref(s.q[k])); }},
      {"nle", [&](int k) { pinocchio::nonLinearEffects(m, d, Ref(s.q[k]), Ref(s.v[k])); }},
      {"fk_hand_jacobian", [&m, &d, &s, &J, f](int k) {
         J.setZero();
         // (VectorXd, Matrix6x): the library's instantiation of this one
         pinocchio::computeFrameJacobian(m, d, s.q[k], f, pinocchio::LOCAL, J);
       }},
      {"rnea_derivatives", [&](int k) {
         pinocchio::computeRNEADerivatives(m, d, Ref(s.q[k]), Ref(s.v[k]), Ref(s.a[k]));
       }},
      {"aba_derivatives", [&](int k) {
         pinocchio::computeABADerivatives(m, d, Ref(s.q[k]), Ref(s.v[k]), Ref(s.a[k]));
       }},
      {"minverse", [&](int k) { pinocchio::computeMinverse(m, d, Ref(s.q[k])); }},
  };
}

// Lines: "joint NAME PARENT TYPE R(9, row-major) t(3) mass com(3) I(9 about the com)" and
// "frame NAME PARENT_JOINT R(9) t(3)".
static Model read_model(const char* path) {
  Model m;
  std::ifstream in(path);
  std::string tag;
  auto se3 = [&]() {
    Eigen::Matrix3d r;
    Eigen::Vector3d t;
    for (int i = 0; i < 9; ++i) in >> r(i / 3, i % 3);
    for (int i = 0; i < 3; ++i) in >> t[i];
    return pinocchio::SE3(r, t);
  };
  while (in >> tag) {
    std::string name;
    int parent;
    in >> name >> parent;
    if (tag == "joint") {
      std::string type;
      in >> type;
      pinocchio::SE3 x = se3();
      double mass;
      Eigen::Vector3d c;
      Eigen::Matrix3d inertia;
      in >> mass;
      for (int i = 0; i < 3; ++i) in >> c[i];
      for (int i = 0; i < 9; ++i) in >> inertia(i / 3, i % 3);
      pinocchio::JointIndex j;
      if (type == "RX") j = m.addJoint(parent, pinocchio::JointModelRX(), x, name);
      else if (type == "RY") j = m.addJoint(parent, pinocchio::JointModelRY(), x, name);
      else if (type == "RZ") j = m.addJoint(parent, pinocchio::JointModelRZ(), x, name);
      else {
        std::fprintf(stderr, "joint type %s not handled\n", type.c_str());
        std::exit(2);
      }
      m.appendBodyToJoint(j, pinocchio::Inertia(mass, c, inertia), pinocchio::SE3::Identity());
      m.addJointFrame(j);
    } else {
      pinocchio::SE3 x = se3();
      auto pf = m.getFrameId(m.names[parent]);
      m.addFrame(pinocchio::Frame(name, parent, pf, x, pinocchio::OP_FRAME));
    }
  }
  return m;
}

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s MODEL_TXT [calls per batch] [rounds]\n", argv[0]);
    return 2;
  }
  const int calls = argc > 2 ? std::atoi(argv[2]) : 2000;
  const int rounds = argc > 3 ? std::atoi(argv[3]) : 60;
  Model model = read_model(argv[1]);
  Data data(model);
  const int nstates = 64;
  States s = states(model.nv, nstates);
  Data::Matrix6x J = Data::Matrix6x::Zero(6, model.nv);
  auto hand = model.getFrameId("panda_hand");

  Model empty;
  empty.addFrame(pinocchio::Frame("f", 0, 0, pinocchio::SE3::Identity(), pinocchio::OP_FRAME));
  Data edata(empty);
  States es = states(0, nstates);
  Data::Matrix6x EJ = Data::Matrix6x::Zero(6, 0);

  auto full = cases(model, data, s, hand, J);
  auto none = cases(empty, edata, es, empty.getFrameId("f"), EJ);
  // warm-up, then round-robin batches (a load burst hits every entry alike)
  std::vector<std::vector<double>> t(full.size()), te(full.size());
  for (size_t c = 0; c < full.size(); ++c)
  {
    if (std::getenv("BENCH_DEBUG")) std::fprintf(stderr, "warm-up %s\n", full[c].name.c_str());
    for (int k = 0; k < 2000; ++k) full[c].run(k % nstates);
    if (std::getenv("BENCH_DEBUG")) std::fprintf(stderr, "warm-up %s (empty model)\n", full[c].name.c_str());
    for (int k = 0; k < 2000; ++k) none[c].run(k % nstates);
  }
  for (int r = 0; r < rounds; ++r) {
    for (size_t c = 0; c < full.size(); ++c) {
      double t0 = thread_ns();
      for (int k = 0; k < calls; ++k) full[c].run(k % nstates);
      t[c].push_back((thread_ns() - t0) / calls);
      t0 = thread_ns();
      for (int k = 0; k < calls; ++k) none[c].run(k % nstates);
      te[c].push_back((thread_ns() - t0) / calls);
    }
  }
  std::printf("pinocchio %s, our Panda (nv = %d), %d rounds x %d calls, thread CPU time\n",
              PINOCCHIO_VERSION, int(model.nv), rounds, calls);
  std::printf("%-18s %10s %10s %14s\n", "ns per call", "best", "median", "empty model");
  for (size_t c = 0; c < full.size(); ++c) {
    auto med = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[v.size() / 2];
    };
    std::printf("%-18s %10.0f %10.0f %14.0f\n", full[c].name.c_str(),
                *std::min_element(t[c].begin(), t[c].end()), med(t[c]),
                *std::min_element(te[c].begin(), te[c].end()));
  }
  return 0;
}
