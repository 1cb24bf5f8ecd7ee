#include "hapnet/dds/telemetry.hpp"

#include <pthread.h>
#include <time.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <stdexcept>

namespace hapnet::dds {
namespace {

std::int64_t MonotonicNow() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

using QosPtr = std::unique_ptr<dds_qos_t, decltype(&dds_delete_qos)>;

constexpr int kMaxRecords = 1000;  // the IDL's bound on TelemetryBatch::records

int Batches(double seconds, double batch_s) {
  return std::max(1, static_cast<int>(std::ceil(seconds / batch_s - 1e-9)));
}

}  // namespace

int RecordsPerBatch(const TelemetryOptions& o, double rate_hz) {
  if (!(o.batch_s > 0.0) || !(rate_hz > 0.0)) {
    throw std::invalid_argument("telemetry.batch_s and the rate must be positive");
  }
  const double n = std::round(o.batch_s * rate_hz);
  if (n > kMaxRecords) {
    throw std::invalid_argument("telemetry.batch_s " + std::to_string(o.batch_s) + " s at " +
                                std::to_string(rate_hz) + " Hz is " + std::to_string(n) +
                                " cycles a batch, above the 1000 a batch holds");
  }
  return std::max(1, static_cast<int>(n));
}

dds_qos_t* CreateTelemetryQos(Endpoint endpoint, int depth, double max_blocking_s) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE,
                       static_cast<dds_duration_t>(max_blocking_s * 1e9));
  dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
  if (endpoint == Endpoint::kTopic) return qos;  // one topic QoS for writers and readers
  // KEEP_ALL on both ends: a writer whose readers are behind by `depth` batches waits (at most
  // max_blocking_s, then the writer thread retries and the node's ring fills) instead of
  // overwriting what they have not acknowledged.
  dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_resource_limits(qos, depth, 1, depth);
  // Cyclone keeps the historical data of a TRANSIENT_LOCAL writer by its durability-service
  // history (the writer history alone retains one sample for late joiners).
  if (endpoint == Endpoint::kWriter) {
    dds_qset_durability_service(qos, 0, DDS_HISTORY_KEEP_LAST, depth, depth, 1, depth);
  }
  return qos;
}

std::string TelemetryTopic(control::Side side) {
  return std::string(control::SideName(side)) + "_telemetry";
}

namespace {

// What is wrong with the label of phase index @p i ("" if nothing).
std::string LabelProblem(std::string_view l, std::size_t i) {
  if (l.empty()) return "phase label " + std::to_string(i + 1) + " is empty";
  const auto which = [&] {
    return "phase label " + std::to_string(i + 1) + " '" + std::string(l) + "'";
  };
  if (l.size() > static_cast<std::size_t>(kMaxPhaseLabelChars)) {
    return which() + " is longer than " + std::to_string(kMaxPhaseLabelChars) + " characters";
  }
  for (const char ch : l) {
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '_' && ch != '-') {
      return which() + " has a character other than a letter, a digit, '_' or '-'";
    }
  }
  return "";
}

}  // namespace

std::string PhaseLabelsProblem(const std::vector<std::string>& labels) {
  if (labels.size() > static_cast<std::size_t>(hapnet_msg_MAX_PHASES)) {
    return std::to_string(labels.size()) + " phases, more than the " +
           std::to_string(hapnet_msg_MAX_PHASES) + " a telemetry batch names";
  }
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (std::string p = LabelProblem(labels[i], i); !p.empty()) return p;
  }
  return "";
}

TelemetryPublisher::TelemetryPublisher(const Participant& participant, control::Side side, int axes,
                                       double rate_hz, const TelemetryOptions& o,
                                       const std::vector<std::string>& phase_labels)
    : axes_(axes),
      per_batch_(RecordsPerBatch(o, rate_hz)),
      period_ns_(static_cast<std::int64_t>(static_cast<double>(per_batch_) / rate_hz * 1e9)),
      ring_(static_cast<std::size_t>(std::max(1.0, std::ceil(o.queue_s * rate_hz)))),
      records_(static_cast<std::size_t>(kMaxRecords)),
      values_(static_cast<std::size_t>(kMaxRecords) * 4 * static_cast<std::size_t>(axes)),
      priority_(o.priority) {
  if (axes < 1 || axes > kMaxAxes) throw std::invalid_argument("telemetry: axes out of range");
  if (const std::string p = PhaseLabelsProblem(phase_labels); !p.empty()) {
    throw std::invalid_argument("telemetry: " + p);
  }
  const std::string name = TelemetryTopic(side);
  const QosPtr qos(CreateTelemetryQos(Endpoint::kWriter, Batches(o.history_s, o.batch_s),
                                      std::min(0.01, o.batch_s)),
                   &dds_delete_qos);
  const QosPtr topic_qos(CreateTelemetryQos(Endpoint::kTopic, 1, 0.01), &dds_delete_qos);
  topic_ = CreateTopic(participant, &hapnet_msg_TelemetryBatch_desc, name, topic_qos.get());
  writer_ = Entity(dds_create_writer(participant.get(), topic_.get(), qos.get(), nullptr));
  Check(writer_.get(), "dds_create_writer " + WireTopicName(participant.settings(), name));
  batch_.side = side == control::Side::kMaster ? 0 : 1;
  batch_.axes = static_cast<std::uint8_t>(axes);
  batch_.records._maximum = static_cast<std::uint32_t>(records_.size());
  batch_.records._buffer = records_.data();
  batch_.records._release = false;
  batch_.axis_values._maximum = static_cast<std::uint32_t>(values_.size());
  batch_.axis_values._buffer = values_.data();
  batch_.axis_values._release = false;
  if (!phase_labels.empty()) {
    labels_.reset(new char[phase_labels.size()][kMaxPhaseLabelChars + 1]());
    for (std::size_t i = 0; i < phase_labels.size(); ++i) {
      std::memcpy(labels_[i], phase_labels[i].c_str(), phase_labels[i].size() + 1);
    }
  }
  batch_.phase_labels._maximum = static_cast<std::uint32_t>(phase_labels.size());
  batch_.phase_labels._length = static_cast<std::uint32_t>(phase_labels.size());
  batch_.phase_labels._buffer = labels_.get();
  batch_.phase_labels._release = false;
  thread_ = std::thread([this] { Run(); });
}

TelemetryPublisher::~TelemetryPublisher() { StopThread(); }

void TelemetryPublisher::SetSession(std::uint32_t session_id) noexcept {
  session_.store(session_id, std::memory_order_release);
}

bool TelemetryPublisher::Offer(const link::CycleRecord& record) noexcept {
  offered_.fetch_add(1, std::memory_order_relaxed);
  if (!ring_.Push(record)) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  const std::size_t n = ring_.size();
  if (n > high_water_.load(std::memory_order_relaxed)) {
    high_water_.store(n, std::memory_order_relaxed);
  }
  return true;
}

bool TelemetryPublisher::WriteOne() noexcept {
  if (!pending_) {
    std::uint32_t k = 0;
    const std::size_t stride = 4 * static_cast<std::size_t>(axes_);
    const std::size_t n = static_cast<std::size_t>(axes_);
    for (const link::CycleRecord* r = ring_.Front(); r != nullptr && k < records_.size();
         r = ring_.Front()) {
      hapnet_msg_TelemetryRecord& w = records_[k];
      w.sequence_number = r->sequence;
      w.sample_time_ns = r->sample_time_ns;
      w.monotonic_time_ns = r->monotonic_time_ns;
      w.status = r->status;
      w.phase = r->phase;
      w.coupling_state = r->coupling_state;
      w.coupling = r->coupling;
      w.mediation = r->mediation;
      w.last_round_trip_ns = r->last_round_trip_ns;
      w.peer_age_s = r->peer_age_s;
      double* v = values_.data() + k * stride;
      std::memcpy(v, r->position_m, n * sizeof(double));
      std::memcpy(v + n, r->velocity_m_per_s, n * sizeof(double));
      std::memcpy(v + 2 * n, r->force_N, n * sizeof(double));
      std::memcpy(v + 3 * n, r->current_A, n * sizeof(double));
      ring_.Pop();
      ++k;
    }
    if (k == 0) return false;
    batch_.session_id = session_.load(std::memory_order_acquire);
    batch_.batch_sequence = ++batch_sequence_;
    batch_.dropped_records = dropped_.load(std::memory_order_relaxed);
    batch_.records._length = k;
    batch_.axis_values._length = static_cast<std::uint32_t>(k * stride);
    pending_ = true;
  }
  const dds_return_t rc = dds_write(writer_.get(), &batch_);
  if (rc == DDS_RETCODE_TIMEOUT) {
    blocked_.fetch_add(1, std::memory_order_relaxed);
    return false;  // kept: written again on the next try
  }
  if (rc < 0) {
    errors_.fetch_add(1, std::memory_order_relaxed);
  } else {
    written_.fetch_add(batch_.records._length, std::memory_order_relaxed);
    batches_.fetch_add(1, std::memory_order_relaxed);
  }
  pending_ = false;
  return rc >= 0;
}

void TelemetryPublisher::Run() noexcept {
  pthread_setname_np(pthread_self(), "telemetry");
  if (priority_ > 0) {
    // Without CAP_SYS_NICE this is refused, and the thread runs at normal priority as before.
    sched_param sp{};
    sp.sched_priority = priority_;
    (void)pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  }
  std::int64_t next = MonotonicNow();
  while (!closing_.load(std::memory_order_relaxed)) {
    next += period_ns_;
    const std::int64_t now = MonotonicNow();
    if (next < now - period_ns_) next = now;  // after a long stall: no burst of empty wakeups
    {
      // Until the next period, or at once when the node closes (not a batch period later).
      std::unique_lock<std::mutex> lock(wake_mu_);
      wake_.wait_until(lock, std::chrono::steady_clock::time_point(std::chrono::nanoseconds(next)),
                       [this] { return closing_.load(std::memory_order_relaxed); });
    }
    // A backlog (after the readers held the writer up) goes out in full batches.
    while (!closing_.load(std::memory_order_relaxed) && WriteOne() &&
           ring_.size() >= static_cast<std::size_t>(per_batch_)) {
    }
  }
}

void TelemetryPublisher::StopThread() noexcept {
  {
    std::lock_guard<std::mutex> lock(wake_mu_);
    closing_.store(true);
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

bool TelemetryPublisher::Flush(double timeout_s) noexcept {
  StopThread();
  const std::int64_t deadline = MonotonicNow() + static_cast<std::int64_t>(timeout_s * 1e9);
  while ((pending_ || ring_.Front() != nullptr) && MonotonicNow() < deadline) {
    (void)WriteOne();
  }
  const bool all_out = !pending_ && ring_.Front() == nullptr;
  const std::int64_t left = deadline - MonotonicNow();
  return all_out && left > 0 && dds_wait_for_acks(writer_.get(), left) == DDS_RETCODE_OK;
}

link::TelemetryCounters TelemetryPublisher::counters() const noexcept {
  link::TelemetryCounters c;
  c.offered = offered_.load(std::memory_order_relaxed);
  c.dropped = dropped_.load(std::memory_order_relaxed);
  c.written = written_.load(std::memory_order_relaxed);
  c.batches = batches_.load(std::memory_order_relaxed);
  c.blocked = blocked_.load(std::memory_order_relaxed);
  c.errors = errors_.load(std::memory_order_relaxed);
  c.queue_capacity = ring_.capacity();
  c.queue_high_water = high_water_.load(std::memory_order_relaxed);
  return c;
}

std::string ValidateTelemetryBatch(const hapnet_msg_TelemetryBatch& b, std::uint8_t side,
                                   int axes) {
  if (b.side != side)
    return "side " + std::to_string(b.side) + ", expected " + std::to_string(side);
  if (b.axes != axes) return std::to_string(b.axes) + " axes, expected " + std::to_string(axes);
  if (b.records._length == 0) return "no records";
  if (b.records._length > kMaxRecords) return "more than 1000 records";
  const std::size_t stride = 4 * static_cast<std::size_t>(axes);
  if (b.axis_values._length != b.records._length * stride) {
    return std::to_string(b.axis_values._length) + " axis values for " +
           std::to_string(b.records._length) + " records of " + std::to_string(axes) +
           " axes (expected " + std::to_string(b.records._length * stride) + ")";
  }
  const std::size_t n = static_cast<std::size_t>(axes);
  for (std::uint32_t k = 0; k < b.records._length; ++k) {
    const double* v = b.axis_values._buffer + k * stride;
    for (std::size_t i = 0; i < stride; ++i) {
      if (!std::isfinite(v[i])) {
        static const char* kinds[4] = {"position", "velocity", "force", "current"};
        return std::string("non-finite ") + kinds[i / n] + " of axis " + std::to_string(i % n + 1) +
               " in record " + std::to_string(k + 1);
      }
    }
    if (k > 0 && b.records._buffer[k].sequence_number <= b.records._buffer[k - 1].sequence_number) {
      return "record sequence numbers not increasing at record " + std::to_string(k + 1);
    }
    const std::uint8_t phase = b.records._buffer[k].phase;
    if (phase != link::kNoPhase && phase >= b.phase_labels._length) {
      return "phase " + std::to_string(phase) + " in record " + std::to_string(k + 1) +
             " has no label (" + std::to_string(b.phase_labels._length) + " labels)";
    }
  }
  for (std::uint32_t i = 0; i < b.phase_labels._length; ++i) {
    const char* l = b.phase_labels._buffer[i];
    if (std::string p = LabelProblem(std::string_view(l, strnlen(l, kMaxPhaseLabelChars + 1)), i);
        !p.empty()) {
      return p;
    }
  }
  return "";
}

namespace {
constexpr int kTakeSamples = 16;  // batches per dds_take
}  // namespace

TelemetrySubscriber::TelemetrySubscriber(const Participant& participant, control::Side side,
                                         int axes, int depth)
    : side_(side == control::Side::kMaster ? 0 : 1), axes_(axes) {
  const std::string name = TelemetryTopic(side);
  const QosPtr qos(CreateTelemetryQos(Endpoint::kReader, depth, 0.01), &dds_delete_qos);
  const QosPtr topic_qos(CreateTelemetryQos(Endpoint::kTopic, 1, 0.01), &dds_delete_qos);
  topic_ = CreateTopic(participant, &hapnet_msg_TelemetryBatch_desc, name, topic_qos.get());
  reader_ = Entity(dds_create_reader(participant.get(), topic_.get(), qos.get(), nullptr));
  Check(reader_.get(), "dds_create_reader " + WireTopicName(participant.settings(), name));
  samples_.resize(kTakeSamples);
  std::memset(samples_.data(), 0, samples_.size() * sizeof(hapnet_msg_TelemetryBatch));
}

TelemetrySubscriber::~TelemetrySubscriber() {
  for (auto& b : samples_) dds_sample_free(&b, &hapnet_msg_TelemetryBatch_desc, DDS_FREE_CONTENTS);
}

int TelemetrySubscriber::Take(
    const std::function<void(const TelemetryBatchInfo&, const link::CycleRecord&)>& on_record) {
  void* buffers[kTakeSamples];
  dds_sample_info_t infos[kTakeSamples];
  for (int i = 0; i < kTakeSamples; ++i) buffers[i] = &samples_[static_cast<std::size_t>(i)];
  int total = 0;
  for (;;) {
    const dds_return_t k = dds_take(reader_.get(), buffers, infos, kTakeSamples, kTakeSamples);
    if (k < 0) return k;
    if (k == 0) break;
    for (int i = 0; i < k; ++i) {
      if (!infos[i].valid_data) continue;
      const auto& b = samples_[static_cast<std::size_t>(i)];
      if (!ValidateTelemetryBatch(b, side_, axes_).empty()) {
        ++invalid_;
        continue;
      }
      TelemetryBatchInfo info;
      info.side = b.side;
      info.axes = b.axes;
      info.session_id = b.session_id;
      info.batch_sequence = b.batch_sequence;
      info.dropped_records = b.dropped_records;
      info.records = static_cast<int>(b.records._length);
      info.phase_labels = b.phase_labels._buffer;
      info.phase_label_count = static_cast<int>(b.phase_labels._length);
      const std::size_t n = static_cast<std::size_t>(axes_);
      link::CycleRecord r;
      for (std::uint32_t j = 0; j < b.records._length; ++j) {
        const hapnet_msg_TelemetryRecord& w = b.records._buffer[j];
        r.sequence = w.sequence_number;
        r.sample_time_ns = w.sample_time_ns;
        r.monotonic_time_ns = w.monotonic_time_ns;
        r.status = w.status;
        r.phase = w.phase;
        r.coupling_state = w.coupling_state;
        r.coupling = w.coupling;
        r.mediation = w.mediation;
        r.last_round_trip_ns = w.last_round_trip_ns;
        r.peer_age_s = w.peer_age_s;
        const double* v = b.axis_values._buffer + j * 4 * n;
        std::memcpy(r.position_m, v, n * sizeof(double));
        std::memcpy(r.velocity_m_per_s, v + n, n * sizeof(double));
        std::memcpy(r.force_N, v + 2 * n, n * sizeof(double));
        std::memcpy(r.current_A, v + 3 * n, n * sizeof(double));
        on_record(info, r);
      }
      ++total;
    }
    if (k < kTakeSamples) break;
  }
  return total;
}

}  // namespace hapnet::dds
