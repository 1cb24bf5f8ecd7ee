#include "hapnet/node/loop_runner.hpp"

#include <pthread.h>

#include <cmath>

namespace hapnet::node {

void LoopRunner::Start(double rate_hz, const RealtimeConfig& realtime, CycleFn cycle) {
  Stop();
  stop_ = false;
  done_ = false;
  started_ = false;
  const std::string pm_qos_warning = cpu_latency_.Request(realtime.cpu_dma_latency_us);
  thread_ = std::thread([this, rate_hz, realtime, pm_qos_warning, cycle = std::move(cycle)] {
    pthread_setname_np(pthread_self(), "hapnet-loop");  // for ps, top and perf
    {
      std::vector<std::string> w = ApplyRealtime(realtime);
      if (!pm_qos_warning.empty()) w.push_back(pm_qos_warning);
      std::lock_guard<std::mutex> lock(warnings_mutex_);
      warnings_ = std::move(w);
    }
    LoopTimer timer(static_cast<std::int64_t>(std::llround(1e9 / rate_hz)));
    timer.Start();
    const std::int64_t origin = timer.deadline_ns();
    started_.store(true, std::memory_order_release);
    while (!stop_.load(std::memory_order_relaxed)) {
      const std::int64_t latency = timer.WaitNext();
      const double t = static_cast<double>(timer.deadline_ns() - origin) * 1e-9;
      if (!cycle(t, latency, timer.overruns())) break;
    }
    done_.store(true, std::memory_order_release);
  });
}

void LoopRunner::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  cpu_latency_.Release();
}

std::vector<std::string> LoopRunner::warnings() const {
  std::lock_guard<std::mutex> lock(warnings_mutex_);
  return warnings_;
}

}  // namespace hapnet::node
