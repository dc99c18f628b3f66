// Measures, with the real firmware: the PING round trip through the pty at
// --speed 1 (wall clock, as a daemon sees it) and the simulation speed at
// --speed 0 (simulated seconds per wall second and per CPU second).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "hydro/simtest/mega_sim.hpp"

int main() {
  using namespace hydro::simtest;
  using Clock = std::chrono::steady_clock;
  {
    MegaSim sim;
    BridgeClient mega(sim.pty_path());
    std::vector<double> ms;
    for (int i = 0; i < 200; ++i) {
      const auto t0 = Clock::now();
      (void)mega.command("PING");
      ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    }
    std::sort(ms.begin(), ms.end());
    std::printf("PING round trip at --speed 1 over %zu pings: min %.2f ms, median %.2f ms, p95 %.2f ms, max %.2f ms\n",
                ms.size(), ms.front(), ms[ms.size() / 2], ms[ms.size() * 95 / 100], ms.back());
  }
  {
    MegaSim sim(MegaSimOptions().with_speed(0));
    BridgeClient mega(sim.pty_path());  // an idle host link: the firmware polls
    const auto s0 = sim.state();
    const auto s1 = sim.wait_for(30.0);
    const double sim_s = s1["sim_time_s"].get<double>() - s0["sim_time_s"].get<double>();
    const double wall_s = s1["wall_time_s"].get<double>() - s0["wall_time_s"].get<double>();
    const double cpu_s = s1["cpu_time_s"].get<double>() - s0["cpu_time_s"].get<double>();
    std::printf("--speed 0: %.1f s simulated in %.2f s wall (%.2fx real time), %.2f s CPU (%.2fx per CPU second)\n",
                sim_s, wall_s, sim_s / wall_s, cpu_s, sim_s / cpu_s);
  }
  return 0;
}
