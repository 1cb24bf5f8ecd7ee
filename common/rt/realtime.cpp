#include "hapnet/rt/realtime.hpp"

#include <sys/resource.h>

#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace hapnet::rt {

std::int64_t MonotonicNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

std::int64_t RealtimeNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

std::vector<std::string> ApplyRealtime(const RealtimeConfig& config) {
  std::vector<std::string> warnings;
  if (config.lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    warnings.push_back(std::string("mlockall failed (") + std::strerror(errno) +
                       "): pages may fault in the loop; raise RLIMIT_MEMLOCK or run with "
                       "CAP_IPC_LOCK");
  }
  if (config.priority > 0) {
    sched_param sp{};
    sp.sched_priority = config.priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (rc != 0) {
      warnings.push_back("SCHED_FIFO priority " + std::to_string(config.priority) + " refused (" +
                         std::strerror(rc) +
                         "): running with normal scheduling; give the "
                         "process CAP_SYS_NICE or LimitRTPRIO");
    }
  }
  if (config.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(config.cpu, &set);
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    if (rc != 0) {
      warnings.push_back("pinning to CPU " + std::to_string(config.cpu) + " failed (" +
                         std::strerror(rc) + ")");
    }
  }
  return warnings;
}

const std::vector<std::string>& CycloneSamplePathThreads() {
  static const std::vector<std::string> names = {"recv", "recvUC", "recvMC", "dq.user"};
  return names;
}

namespace {

// Calls fn(tid, name) for every thread of this process whose name is in names.
template <typename Fn>
void ForEachThread(const std::vector<std::string>& names, Fn&& fn) {
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc/self/task", ec)) {
    std::ifstream comm(entry.path() / "comm");
    std::string name;
    std::getline(comm, name);
    if (std::find(names.begin(), names.end(), name) == names.end()) continue;
    fn(static_cast<pid_t>(std::stol(entry.path().filename().string())), name);
  }
}

}  // namespace

std::vector<std::string> ApplyRealtimeToThreads(const std::vector<std::string>& names,
                                                const RealtimeConfig& config) {
  std::vector<std::string> warnings;
  ForEachThread(names, [&](pid_t tid, const std::string& name) {
    if (config.priority > 0) {
      sched_param sp{};
      sp.sched_priority = config.priority;
      if (sched_setscheduler(tid, SCHED_FIFO, &sp) != 0) {
        warnings.push_back("thread " + name + ": SCHED_FIFO " + std::to_string(config.priority) +
                           " refused (" + std::strerror(errno) + ")");
      }
    }
    if (config.cpu >= 0) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(config.cpu, &set);
      if (sched_setaffinity(tid, sizeof(set), &set) != 0) {
        warnings.push_back("thread " + name + ": pinning to CPU " + std::to_string(config.cpu) +
                           " failed (" + std::strerror(errno) + ")");
      }
    }
  });
  return warnings;
}

std::vector<std::string> NiceThreads(const std::vector<std::string>& names, int nice) {
  std::vector<std::string> warnings;
  ForEachThread(names, [&](pid_t tid, const std::string& name) {
    if (setpriority(PRIO_PROCESS, static_cast<id_t>(tid), nice) != 0) {
      warnings.push_back("thread " + name + ": nice " + std::to_string(nice) + " refused (" +
                         std::strerror(errno) + ")");
    }
  });
  return warnings;
}

std::string CpuLatencyRequest::Request(int latency_us) {
  Release();
  if (latency_us < 0) return "";
  const int fd = open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
  if (fd < 0) {
    return std::string("/dev/cpu_dma_latency: ") + std::strerror(errno) +
           ": idle CPUs may sleep deeply and wake the loop late (run as root or give write "
           "access to the file)";
  }
  const std::int32_t value = latency_us;
  if (write(fd, &value, sizeof(value)) != static_cast<ssize_t>(sizeof(value))) {
    const std::string what = std::strerror(errno);
    close(fd);
    return "/dev/cpu_dma_latency: writing " + std::to_string(latency_us) + " us failed: " + what;
  }
  fd_ = fd;
  return "";
}

void CpuLatencyRequest::Release() noexcept {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
}

void LoopTimer::Start() noexcept { deadline_ns_ = MonotonicNs() + period_ns_; }

std::int64_t LoopTimer::WaitNext() noexcept {
  const std::int64_t now = MonotonicNs();
  if (now > deadline_ns_) {
    // The cycle ran past its deadline. More than a period late: restart the schedule from now
    // rather than running a burst of catch-up cycles.
    ++overruns_;
    if (now > deadline_ns_ + period_ns_) deadline_ns_ = now;
  }
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns_ / 1000000000LL);
  ts.tv_nsec = static_cast<long>(deadline_ns_ % 1000000000LL);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
  const std::int64_t latency = MonotonicNs() - deadline_ns_;
  deadline_ns_ += period_ns_;
  return latency;
}

}  // namespace hapnet::rt
