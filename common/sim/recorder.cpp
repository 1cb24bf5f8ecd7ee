#include "hapnet/sim/recorder.hpp"

#include <sstream>

namespace hapnet::sim {
namespace {

std::vector<std::string> ExtraColumns(int n) {
  std::vector<std::string> extras;
  for (const char* q : {"m_i", "s_i"}) {
    for (int i = 1; i <= n; ++i) extras.push_back(q + std::to_string(i));
  }
  extras.push_back("ball_x_m");
  extras.push_back("ball_y_m");
  // The rows whose sample went to the peer (all without a deadband).
  extras.push_back("m_sent");
  extras.push_back("s_sent");
  return extras;
}

}  // namespace

record::Metadata RecordingMetadata(const Scenario& scenario, const LinkParameters& link,
                                   double record_rate_hz) {
  return {{"scenario", scenario.name},
          {"source", scenario.source_file},
          {"angles_deg", record::JoinNumbers(scenario.angles_deg)},
          {"rate_hz", std::to_string(scenario.rate_hz)},
          {"record_rate_hz", std::to_string(record_rate_hz)},
          {"link_delay_s", std::to_string(link.delay_s)},
          {"link_jitter_s", std::to_string(link.jitter_s)},
          {"link_loss_rate", std::to_string(link.loss_rate)},
          {"link_deadband",
           scenario.deadband.enabled
               ? std::string(control::DeadbandSpaceName(scenario.deadband.space)) + " " +
                     control::DeadbandReconstructionName(scenario.deadband.reconstruction)
               : std::string("off")},
          {"generator", "hapnet-sim"}};
}

LockstepRecorder::LockstepRecorder(const Scenario& scenario, const LinkParameters& link,
                                   double record_rate_hz, const std::string& path)
    : n_(scenario.axes()),
      stride_(static_cast<std::size_t>(1 + 6 * n_ + 4)),
      writer_(path, RecordingMetadata(scenario, link, record_rate_hz), n_, true, ExtraColumns(n_)) {
  for (const auto& p : scenario.phases) labels_.push_back(p.label);
  for (Batch& b : batches_) {
    b.values.resize(stride_ * kBatchRows);
    b.phase.resize(kBatchRows);
    free_.push_back(&b);
  }
  current_ = free_.front();
  free_.pop_front();
  thread_ = std::thread([this] { WriterLoop(); });
}

LockstepRecorder::~LockstepRecorder() {
  try {
    Close();
  } catch (...) {
  }
}

void LockstepRecorder::Write(const LockstepSimulation& sim) {
  const auto& m = sim.master_state();
  const auto& s = sim.slave_state();
  double* v = current_->values.data() + stride_ * static_cast<std::size_t>(current_->rows);
  *v++ = sim.sample_time_s();
  for (const AxisVector* a : {&m.position_m, &s.position_m, &m.force_N, &s.force_N}) {
    for (int i = 0; i < n_; ++i) *v++ = (*a)(i);
  }
  for (int i = 0; i < n_; ++i) *v++ = m.current_A(i);
  for (int i = 0; i < n_; ++i) *v++ = s.current_A(i);
  *v++ = sim.slave_plant().ball_x_m();
  *v++ = sim.slave_plant().ball_y_m();
  *v++ = sim.master_transmitted() ? 1.0 : 0.0;
  *v = sim.slave_transmitted() ? 1.0 : 0.0;
  current_->phase[static_cast<std::size_t>(current_->rows)] = sim.phase_index();
  if (++current_->rows == kBatchRows) Hand(current_);
}

void LockstepRecorder::Hand(Batch* full) {
  std::unique_lock lock(mutex_);
  if (error_) std::rethrow_exception(error_);
  full_.push_back(full);
  changed_.notify_all();
  changed_.wait(lock, [this] { return !free_.empty() || error_; });
  if (error_) std::rethrow_exception(error_);
  current_ = free_.front();
  free_.pop_front();
  current_->rows = 0;
}

void LockstepRecorder::WriterLoop() {
  record::RecordingRow row;
  for (AxisVector* a :
       {&row.master_position_m, &row.slave_position_m, &row.master_force_N, &row.slave_force_N}) {
    a->resize(n_);
  }
  for (;;) {
    Batch* b = nullptr;
    {
      std::unique_lock lock(mutex_);
      changed_.wait(lock, [this] { return !full_.empty() || closing_; });
      if (full_.empty()) return;  // closing, and everything written
      b = full_.front();
      full_.pop_front();
    }
    try {
      for (int r = 0; r < b->rows; ++r) {
        const double* v = b->values.data() + stride_ * static_cast<std::size_t>(r);
        row.t_s = *v++;
        for (AxisVector* a : {&row.master_position_m, &row.slave_position_m, &row.master_force_N,
                              &row.slave_force_N}) {
          for (int i = 0; i < n_; ++i) (*a)(i) = *v++;
        }
        writer_.Write(row, labels_[static_cast<std::size_t>(b->phase[static_cast<std::size_t>(r)])],
                      v);
      }
    } catch (...) {
      std::lock_guard lock(mutex_);
      error_ = std::current_exception();
      changed_.notify_all();
      return;
    }
    std::lock_guard lock(mutex_);
    free_.push_back(b);
    changed_.notify_all();
  }
}

void LockstepRecorder::Close() {
  if (closed_) return;
  closed_ = true;
  {
    std::lock_guard lock(mutex_);
    if (current_ != nullptr && current_->rows > 0 && !error_) full_.push_back(current_);
    current_ = nullptr;
    closing_ = true;
    changed_.notify_all();
  }
  if (thread_.joinable()) thread_.join();
  if (error_) std::rethrow_exception(error_);
  writer_.Close();
}

std::unique_ptr<Plant> MakeSidePlant(const Scenario& s, control::Side side, int substeps) {
  if (side == control::Side::kMaster) {
    auto hand = std::make_unique<HandPlant>(s.axes(), s.motor, s.hand, substeps,
                                            std::make_shared<ScenarioIntent>(s));
    hand->ResetToIntent(0.0);
    return hand;
  }
  auto ball = std::make_unique<BallPlant>(s.angles_rad(), s.motor, s.ball, substeps);
  // The fingertips start at the operator's initial grasp, so first contact needs no big move.
  ball->Reset(AxisVector::Constant(s.axes(), s.initial_grasp_m));
  return ball;
}

}  // namespace hapnet::sim
