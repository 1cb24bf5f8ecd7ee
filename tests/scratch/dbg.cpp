#include <cstdio>
#include <cstdlib>
#include "hapnet/sim/lockstep.hpp"
using namespace hapnet;
int main(int argc, char** argv) {
  sim::Scenario s = sim::LoadScenario(argv[1]);
  sim::LinkParameters l = s.link; l.delay_s = atof(argv[2]);
  double a = atof(argv[3]), b = atof(argv[4]);
  int every = argc > 5 ? atoi(argv[5]) : 250;
  sim::LockstepSimulation sim(s, l);
  const auto cycles = static_cast<std::uint64_t>(s.duration_s() * s.rate_hz);
  for (std::uint64_t k = 0; k < cycles; ++k) {
    sim.Step();
    double t = sim.sample_time_s();
    if (t < a || t > b || k % every) continue;
    const auto& r = sim.master_cycle().model_renderer();
    const auto& ps = sim.slave_state();
    std::printf("%.3f E %.5f | xm", t, r.energy_J());
    for (int i = 0; i < 5; ++i) std::printf(" %5.2f", sim.master_state().position_m(i) * 1e3);
    std::printf(" | fm");
    for (int i = 0; i < 5; ++i) std::printf(" %5.2f", sim.master_state().force_N(i));
    std::printf(" | raw");
    for (int i = 0; i < 5; ++i) std::printf(" %5.2f", r.model_force_N()(i));
    std::printf(" | lim");
    for (int i = 0; i < 5; ++i) std::printf(" %5.2f", r.limited_N()(i));
    std::printf(" | fs");
    for (int i = 0; i < 5; ++i) std::printf(" %5.2f", ps.force_N(i));
    std::printf(" | k");
    for (int i = 0; i < 5; ++i) std::printf(" %5.0f", ps.model_stiffness_N_per_m(i));
    std::printf("\n");
  }
}
