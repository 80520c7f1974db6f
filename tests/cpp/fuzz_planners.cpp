// Fuzz driver of the three planners (modal, direct, critical): random and adversarial
// trigger states, limits, mass matrices and models, after a list of seeds (inputs that
// once slipped past the planners' gate). Every call must either refuse, with a finite
// bound in its report and `out` untouched (ErrorNumerical aside), or return a plan that is
// finite and at rest at its end, checked here by sampling.
//
//   modalbrake_fuzz [seconds] [seed]    (or MODALBRAKE_FUZZ_SECONDS, MODALBRAKE_FUZZ_SEED)
//   modalbrake_fuzz --case I [seed]     replays random case I
//
// 0 seconds runs the seeds only. Exit status 1 on the first failures (up to 10 printed).
#include <algorithm>
#include <cfloat>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "modalbrake/instantiations.hpp"
#include "test_support.hpp"

namespace modalbrake::test {
namespace {

using VectorX = Eigen::VectorXd;
using MatrixX = Eigen::MatrixXd;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kSentinel = 12345.0;  // a duration no planner writes on a refusal

struct Case {
  JointLimits<Dynamic> L{0};
  BrakeInput<Dynamic> in{0};
  StopModel<Dynamic> model{0};
  bool with_model = false;
  std::string origin;
};

/// Values that break planners: non-finite, huge, tiny, signed zeros, range edges.
const double kSprinkle[] = {kNaN, kInf, -kInf, 1e300, -1e300, 1e150, 1e-150, 1e-300, -1e-300, DBL_MIN,
                            std::numeric_limits<double>::denorm_min(), 0.0, -0.0, -1.0, kMaxVelocity,
                            kMaxAcceleration * (1 + 1e-12), kMaxTorque, kMaxInertia * 2, kRestVelocity,
                            0.5 * kRestVelocity, 2.0 * kRestVelocity, kMinLimit, 0.5 * kMinLimit};

Case from_state(const RandomState& s, const char* origin) {
  Case c;
  const Index n = s.M.rows();
  c.L = s.L;
  c.in = trigger_input(s);
  c.model = StopModel<Dynamic>(n);
  c.origin = origin;
  return c;
}

MatrixX with_eigenvalues(std::mt19937& rng, const VectorX& m) {
  const MatrixX R = random_orthogonal(rng, int(m.size()));
  const MatrixX M = R * m.asDiagonal() * R.transpose();
  return 0.5 * (M + M.transpose());
}

/// Entries uniform in [-1, 1].
MatrixX uniform(std::mt19937& rng, Index rows, Index cols = 1) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  MatrixX A(rows, cols);
  for (Index i = 0; i < A.size(); ++i) A(i) = u(rng);
  return A;
}

double log_uniform(std::mt19937& rng, double lo, double hi) {
  return std::pow(10.0, std::uniform_real_distribution<double>(lo, hi)(rng));
}

/// The inputs that once gave Ok plans with inf, NaN or a velocity jump, or read past an
/// array: each a case of its own.
std::vector<Case> seeds(unsigned seed) {
  std::vector<Case> cases;
  std::mt19937 rng(seed);
  for (double tiny : {1e-300, DBL_MIN, std::numeric_limits<double>::denorm_min()}) {
    Case c = from_state(random_state(rng, 7), "near-rest velocity");
    c.in.dq.setZero();
    c.in.ddq.setZero();
    c.in.dq[2] = tiny;
    cases.push_back(c);
    Case moving = from_state(random_state(rng, 7), "moving, one joint near rest");
    moving.in.dq[4] = tiny;
    cases.push_back(moving);
  }
  for (double huge : {1e300, -1e300, 1e200}) {
    Case c = from_state(random_state(rng, 7), "huge velocity");
    c.in.dq[1] = huge;
    cases.push_back(c);
    Case m = from_state(random_state(rng, 7), "huge mass matrix");
    m.in.M *= std::abs(huge);
    cases.push_back(m);
    Case l = from_state(random_state(rng, 7), "huge limit");
    l.L.ddq_max[3] = std::abs(huge);
    cases.push_back(l);
  }
  for (double smallest : {1e-13, -7e-17, 0.0}) {
    Case c = from_state(random_state(rng, 7), "singular mass matrix");
    VectorX m(7);
    m << 1.0, 0.8, 0.5, 0.3, 0.2, 0.1, smallest;
    c.in.M = with_eigenvalues(rng, m);
    cases.push_back(c);
    Case p = from_state(random_state(rng, 7), "singular mass matrix along the stop");
    p.with_model = true;
    p.model.add(0.0, c.in.M, p.in);
    cases.push_back(p);
  }
  {
    Case c = from_state(random_state(rng, 7), "limits validate() refuses");
    c.L.ddq_max[1] = -1.0;
    cases.push_back(c);
    Case q = from_state(random_state(rng, 7), "inverted position limits");
    q.L.q_min[0] = q.L.q_max[0] + 1.0;
    cases.push_back(q);
  }
  {
    Case c = from_state(random_state(rng, 7), "model count beyond capacity");
    c.with_model = true;
    c.model.instants = StopModel<Dynamic>::kMaxInstants + 1;
    for (auto& at : c.model.instant) at.dtau_reserve.setConstant(1.0);
    cases.push_back(c);
  }
  {
    Case c = from_state(random_state(rng, 2), "last ramp below one ulp");
    c.L.q_min.setConstant(-kMaxPosition);
    c.L.q_max.setConstant(kMaxPosition);
    c.L.dq_max.setConstant(kMaxVelocity);
    c.L.ddq_max.setConstant(1e-3);
    c.L.dddq_max.setConstant(kMaxJerk);
    c.L.tau_max.setConstant(kMaxTorque);
    c.L.tau_min = -c.L.tau_max;
    c.L.dtau_max.setConstant(kMaxTorqueRate);
    c.in = BrakeInput<Dynamic>(2);
    c.in.dq << kMaxVelocity, 0.3 * kMaxVelocity;
    cases.push_back(c);
  }
  {
    Case c = from_state(random_state(rng, 7), "at the velocity limit, accelerating along");
    for (Index j = 0; j < 7; ++j) {
      c.in.dq[j] = (j % 2 ? -1.0 : 1.0) * c.L.dq_max[j];
      c.in.ddq[j] = 0.8 * (j % 2 ? -1.0 : 1.0) * c.L.ddq_max[j];
    }
    cases.push_back(c);
  }
  return cases;
}

/// Sets entry `i` of x (row-major for a matrix, kept symmetric if asked) to v, or multiplies it by v.
void sprinkle(std::mt19937& rng, Eigen::Ref<MatrixX> x, bool symmetric) {
  const double v = kSprinkle[rng() % (sizeof(kSprinkle) / sizeof(kSprinkle[0]))];
  const Index r = Index(rng() % x.rows()), c = Index(rng() % x.cols());
  double& entry = x(r, c);
  entry = rng() % 2 ? v : entry * v;
  if (symmetric && x.rows() == x.cols()) x(c, r) = entry;
}

Case random_case(unsigned seed, long index) {
  std::mt19937 rng(seed ^ unsigned(index * 2654435761u));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int dofs = u(rng) < 0.05 ? kMaxDynamicDofs : 1 + int(rng() % 7);
  Case c = from_state(random_state(rng, dofs), "random");
  const Index n = dofs;
  auto vector = [&](VectorX& v) { Eigen::Map<MatrixX> m(v.data(), v.size(), 1); sprinkle(rng, m, false); };
  const int kind = int(rng() % 8);
  switch (kind) {
    case 0: {  // 1-3 entries anywhere replaced or multiplied
      c.origin = "sprinkled";
      for (int k = 1 + int(rng() % 3); k > 0; --k) {
        switch (rng() % 14) {
          case 0: { VectorX v = c.in.q; vector(v); c.in.q = v; break; }
          case 1: { VectorX v = c.in.dq; vector(v); c.in.dq = v; break; }
          case 2: { VectorX v = c.in.ddq; vector(v); c.in.ddq = v; break; }
          case 3: { MatrixX M = c.in.M; sprinkle(rng, M, u(rng) < 0.8); c.in.M = M; break; }
          case 4: { MatrixX M = c.in.Mdot; sprinkle(rng, M, true); c.in.Mdot = M; break; }
          case 5: { VectorX v = c.in.n; vector(v); c.in.n = v; break; }
          case 6: { VectorX v = c.L.q_min; vector(v); c.L.q_min = v; break; }
          case 7: { VectorX v = c.L.q_max; vector(v); c.L.q_max = v; break; }
          case 8: { VectorX v = c.L.dq_max; vector(v); c.L.dq_max = v; break; }
          case 9: { VectorX v = c.L.ddq_max; vector(v); c.L.ddq_max = v; break; }
          case 10: { VectorX v = c.L.dddq_max; vector(v); c.L.dddq_max = v; break; }
          case 11: { VectorX v = c.L.tau_min; vector(v); c.L.tau_min = v; break; }
          case 12: { VectorX v = c.L.tau_max; vector(v); c.L.tau_max = v; break; }
          default: { VectorX v = c.L.dtau_max; vector(v); c.L.dtau_max = v; break; }
        }
      }
      break;
    }
    case 1: {  // velocities and accelerations near rest
      c.origin = "near rest";
      for (Index j = 0; j < n; ++j) {
        if (u(rng) < 0.5) c.in.dq[j] = (u(rng) < 0.5 ? -1 : 1) * log_uniform(rng, -330, -6);
        if (u(rng) < 0.3) c.in.ddq[j] = (u(rng) < 0.5 ? -1 : 1) * log_uniform(rng, -330, -6);
      }
      break;
    }
    case 2: {  // mass matrices near singular, or indefinite
      c.origin = "near-singular M";
      VectorX m(n);
      for (Index i = 0; i < n; ++i) m[i] = log_uniform(rng, -2, 1);
      m[rng() % n] = m.maxCoeff() * (u(rng) < 0.8 ? log_uniform(rng, -17, -9) : -log_uniform(rng, -17, -1));
      c.in.M = with_eigenvalues(rng, m);
      break;
    }
    case 3: {  // limits anywhere in their range
      c.origin = "extreme limits";
      for (Index j = 0; j < n; ++j) {
        c.L.dq_max[j] = log_uniform(rng, -6, 3);
        c.L.ddq_max[j] = log_uniform(rng, -6, 5);
        c.L.dddq_max[j] = log_uniform(rng, -6, 8);
        c.L.tau_max[j] = log_uniform(rng, -6, 6);
        c.L.tau_min[j] = -log_uniform(rng, -6, 6);
        c.L.dtau_max[j] = log_uniform(rng, -6, 9);
        c.in.dq[j] = (u(rng) - 0.5) * 2.0 * c.L.dq_max[j];
        c.in.ddq[j] = 0.0;
        c.in.n[j] = 0.0;
      }
      break;
    }
    case 4: {  // at the velocity limit, accelerating along the motion
      c.origin = "velocity limit, accelerating";
      for (Index j = 0; j < n; ++j) {
        const double s = u(rng) < 0.5 ? -1.0 : 1.0;
        c.in.dq[j] = s * c.L.dq_max[j];
        c.in.ddq[j] = s * (0.5 + 0.5 * u(rng)) * c.L.ddq_max[j] * 0.05;
      }
      break;
    }
    case 5: {  // magnitudes scaled towards the range's ends
      c.origin = "scaled";
      const double k = log_uniform(rng, -8, 8);
      c.in.dq *= k;
      c.in.M *= log_uniform(rng, -8, 6);
      break;
    }
    default:
      break;  // plain random, and below a model
  }
  if (u(rng) < 0.5) {
    c.with_model = true;
    StopModel<Dynamic>& m = c.model;
    const int counts[] = {-1, 0, 1, 2, 3, 4, 4, 4, 5, 7};
    m.instants = counts[rng() % 10];
    m.timed = u(rng) < 0.8;
    double t = 0.0;
    for (int k = 0; k < StopModel<Dynamic>::kMaxInstants; ++k) {
      ModelInstant<Dynamic>& at = m.instant[k];
      MatrixX E = uniform(rng, n, n) * 0.05;
      MatrixX M = c.in.M.allFinite() ? MatrixX(c.in.M + 0.5 * (E + E.transpose()) * c.in.M.cwiseAbs().maxCoeff())
                                     : MatrixX::Identity(n, n);
      if (u(rng) < 0.1) sprinkle(rng, M, u(rng) < 0.8);
      at.M = M;
      t += 0.05 * u(rng);
      at.t = u(rng) < 0.8 ? t : (u(rng) < 0.5 ? kNaN : kSprinkle[rng() % 6]);
      if (u(rng) < 0.5) at.n = c.in.n;
      if (u(rng) < 0.5) at.dtau_reserve = (uniform(rng, n).array().abs() * 0.5).matrix().cwiseProduct(c.L.dtau_max);
      if (u(rng) < 0.5) at.dtau_shift = VectorX(uniform(rng, n)).cwiseProduct(c.L.dtau_max) * 0.2;
      if (u(rng) < 0.3) at.Mdot = c.in.Mdot;
      if (u(rng) < 0.3) at.dn_dv = uniform(rng, n, n);
      if (u(rng) < 0.05) { MatrixX D = at.Mdot; sprinkle(rng, D, true); at.Mdot = D; }
      if (u(rng) < 0.05) { VectorX r = at.dtau_reserve; vector(r); at.dtau_reserve = r; }
    }
    m.dtau_reserve = (uniform(rng, n).array().abs() * 0.3).matrix().cwiseProduct(c.L.dtau_max);
    m.dtau_shift = VectorX(uniform(rng, n)).cwiseProduct(c.L.dtau_max) * 0.1;
    m.dn_dv = uniform(rng, n, n) * 0.5;
    if (u(rng) < 0.05) { VectorX r = m.dtau_reserve; vector(r); m.dtau_reserve = r; }
    if (u(rng) < 0.05) { VectorX r = m.dtau_shift; vector(r); m.dtau_shift = r; }
    if (u(rng) < 0.05) { MatrixX D = m.dn_dv; sprinkle(rng, D, false); m.dn_dv = D; }
  }
  return c;
}

/// The sampled check of a returned plan: finite at 33 instants and just before rest,
/// where the speed is rounding of the stop's velocity scale.
template <class Plan>
const char* plan_problem(const Plan& plan, const BrakeInput<Dynamic>& in) {
  if (!(std::isfinite(plan.duration) && plan.duration >= 0.0)) return "duration not finite";
  if (!plan.q_stop.allFinite()) return "rest position not finite";
  BrakeSample<Dynamic> x(plan.dofs());
  double largest = in.ddq.cwiseAbs().maxCoeff();
  auto finite = [&] {
    return x.q.allFinite() && x.dq.allFinite() && x.ddq.allFinite() && x.dddq.allFinite() && x.tau.allFinite();
  };
  for (int i = 0; i <= 32; ++i) {
    plan.sample(plan.duration * i / 32.0, x);
    if (!finite()) return "a sample not finite";
    largest = std::max(largest, x.ddq.cwiseAbs().maxCoeff());
  }
  plan.sample(std::nextafter(plan.duration, 0.0), x);
  if (!finite()) return "the last sample not finite";
  const double scale = in.dq.cwiseAbs().maxCoeff() + largest * plan.duration;
  if (!(x.dq.cwiseAbs().maxCoeff() <= 1e-6 * scale)) return "not at rest at the end (velocity jumps)";
  return nullptr;
}

struct Tally {
  long calls = 0, ok = 0, failures = 0;
};

/// The contract of one call: a refusal with a finite bound and `out` untouched, or a sound plan.
template <class Plan>
void judge(const InputError& e, const Plan& plan, const Case& c, const char* method, const std::string& where,
           Tally& tally) {
  ++tally.calls;
  const char* problem = nullptr;
  char text[256];
  if (e.ok()) {
    ++tally.ok;
    problem = plan_problem(plan, c.in);
  } else {
    format_message(e, text, sizeof(text));
    if (!std::isfinite(e.bound)) problem = "report bound not finite";
    else if (e.code != Result::ErrorNotFinite && !std::isfinite(e.value)) problem = "report value not finite";
    else if (e.code != Result::ErrorNumerical && plan.duration != kSentinel) problem = "refusal wrote the plan";
    else if (text[0] == '\0') problem = "empty message";
  }
  if (!problem) return;
  if (++tally.failures <= 10)
    std::printf("FAIL %s (%s, %s): %s; report: %s\n", where.c_str(), c.origin.c_str(), method, problem,
                message(e).c_str());
}

void run_case(const Case& c, const std::string& where, Tally& tally) {
  const Index n = c.L.dofs();
  if (n < 1 || n > kMaxDynamicDofs) return;
  for (LimitsMethod m : {LimitsMethod::Conservative, LimitsMethod::Optimized, LimitsMethod::Orthant}) {
    ModalPlanner<Dynamic> planner(c.L, m);
    BrakePlan<Dynamic> plan(n);
    plan.duration = kSentinel;
    const InputError e = planner.plan(c.in, plan);
    judge(e, plan, c, to_string(m), where, tally);
  }
  {
    DirectPlanner<Dynamic> planner(c.L);
    DirectPlan<Dynamic> plan(n);
    plan.duration = kSentinel;
    const InputError e = c.with_model ? planner.plan(c.in, c.model, plan) : planner.plan(c.in, plan);
    judge(e, plan, c, "direct", where, tally);
  }
  {
    CriticalPlanner<Dynamic> planner(c.L);
    KnotPlan<Dynamic> plan(n);
    plan.duration = kSentinel;
    const InputError e = c.with_model ? planner.plan(c.in, c.model, plan) : planner.plan(c.in, plan);
    judge(e, plan, c, "critical", where, tally);
  }
}

int fuzz(int argc, char** argv) {
  double seconds = 30.0;
  unsigned seed = 1;
  long replay = -1;
  if (const char* s = std::getenv("MODALBRAKE_FUZZ_SECONDS")) seconds = std::atof(s);
  if (const char* s = std::getenv("MODALBRAKE_FUZZ_SEED")) seed = unsigned(std::atol(s));
  int positional = 0;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--case") == 0 && i + 1 < argc) {
      replay = std::atol(argv[++i]);
    } else if (positional++ == 0 && replay < 0) {
      seconds = std::atof(argv[i]);
    } else {
      seed = unsigned(std::atol(argv[i]));
    }
  }
  Tally tally;
  if (replay >= 0) {
    run_case(random_case(seed, replay), "case " + std::to_string(replay), tally);
    std::printf("modalbrake fuzz: case %ld seed %u: %ld calls, %ld failures\n", replay, seed, tally.calls, tally.failures);
    return tally.failures ? 1 : 0;
  }
  const std::vector<Case> list = seeds(seed);
  for (size_t i = 0; i < list.size(); ++i) run_case(list[i], "seed case " + std::to_string(i), tally);
  const long seeded = tally.calls;
  const auto start = std::chrono::steady_clock::now();
  long cases = 0;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < seconds &&
         tally.failures < 10) {
    run_case(random_case(seed, cases), "case " + std::to_string(cases) + " (--case " + std::to_string(cases) +
                                           " " + std::to_string(seed) + ")", tally);
    ++cases;
  }
  std::printf("modalbrake fuzz: seed %u, %zu seed cases and %ld random cases in %.0f s: %ld calls (%ld seeded), "
              "%ld plans returned, %ld failures\n",
              seed, list.size(), cases, seconds, tally.calls, seeded, tally.ok, tally.failures);
  return tally.failures ? 1 : 0;
}

}  // namespace
}  // namespace modalbrake::test

int main(int argc, char** argv) { return modalbrake::test::fuzz(argc, argv); }
