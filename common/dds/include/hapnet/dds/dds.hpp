#pragma once
/// @file
/// Small RAII wrappers over the Cyclone DDS C API, with the QoS hapnet uses for real-time topics
/// (best-effort, KEEP_LAST 1, ordered by source timestamp). Setup functions throw DdsError with
/// the Cyclone return code text; the per-sample calls are noexcept and return the code.

#include <dds/dds.h>

#include <stdexcept>
#include <string>

#include "hapnet/dds/security.hpp"

namespace hapnet::dds {

/// A Cyclone DDS call failed during setup.
class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Throws DdsError "what: dds_strretcode(rc)" if @p rc is negative; returns it otherwise.
dds_return_t Check(dds_return_t rc, const std::string& what);

/// Where and how to meet the peers.
struct DdsSettings {
  int domain = 0;                        ///< DDS domain id, 0..230.
  std::string topic_prefix = "hapnet_";  ///< Prepended to every topic name.
  /// Cyclone DDS XML file (interfaces, peers); empty: Cyclone's default or $CYCLONEDDS_URI.
  std::string config_file;
  SecuritySettings security;  ///< DDS Security credentials; off unless security.enabled.
  /// Write from the loop thread (fastest; right where a send can never block, as on loopback)
  /// or from a sender thread woken per sample (needed where a link can go down: a blocking UDP
  /// send then waits seconds for ARP to give up).
  bool publish_from_thread = false;
  /// ROS 2 naming on the wire: topics "rt/<prefix><name>" and type names
  /// "hapnet::msg::dds_::StateSample_" (as rmw_cyclonedds names them), so that ROS 2 tools see
  /// the topics. Off: "<prefix><name>" and "hapnet::msg::StateSample". Every participant of a
  /// system must use the same naming.
  bool ros2_naming = false;
};

/// The topic name on the wire for @p name under @p settings (prefix, ROS 2 naming).
std::string WireTopicName(const DdsSettings& settings, const std::string& name);
/// The type name on the wire of the IDL type @p idl_name (hapnet::msg::StateSample) under
/// ROS 2 naming (hapnet::msg::dds_::StateSample_), or @p idl_name unchanged.
std::string WireTypeName(const DdsSettings& settings, const std::string& idl_name);

/// Owns one DDS entity handle; deletes it on destruction.
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t handle) : handle_(handle) {}
  Entity(Entity&& other) noexcept : handle_(other.handle_) { other.handle_ = 0; }
  Entity& operator=(Entity&& other) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  ~Entity();
  dds_entity_t get() const noexcept { return handle_; }

 private:
  dds_entity_t handle_ = 0;
};

/// A domain participant, with the domain created from the settings' XML file if one is given.
class Participant {
 public:
  /// @throws DdsError if the config file is missing or Cyclone refuses it.
  explicit Participant(const DdsSettings& settings);
  dds_entity_t get() const noexcept { return participant_.get(); }
  const DdsSettings& settings() const noexcept { return settings_; }

 private:
  DdsSettings settings_;
  Entity domain_;
  Entity participant_;
};

/// Creates (or finds) the topic "<prefix><name>" of type @p descriptor.
Entity CreateTopic(const Participant& p, const dds_topic_descriptor_t* descriptor,
                   const std::string& name);
/// As above, with the topic QoS @p qos (the telemetry topics: reliable) instead of the real-time
/// one.
Entity CreateTopic(const Participant& p, const dds_topic_descriptor_t* descriptor,
                   const std::string& name, const dds_qos_t* qos);

/// A best-effort, KEEP_LAST 1 writer of samples of type T.
template <class T>
class Writer {
 public:
  Writer(const Participant& p, const dds_topic_descriptor_t* descriptor, const std::string& name);
  /// Publishes @p sample with source timestamp @p source_time_ns (CLOCK_REALTIME, [ns]).
  dds_return_t Write(const T& sample, dds_time_t source_time_ns) noexcept {
    return dds_write_ts(writer_.get(), &sample, source_time_ns);
  }
  /// Number of matched readers, or a negative return code.
  int MatchedReaders() const noexcept;
  dds_entity_t get() const noexcept { return writer_.get(); }

 private:
  Entity topic_;
  Entity writer_;
};

/// A best-effort reader of samples of type T, taken by polling. Control nodes keep the
/// newest sample only (KEEP_LAST 1); a recorder keeps a deeper history so that it sees every
/// sample.
template <class T>
class Reader {
 public:
  Reader(const Participant& p, const dds_topic_descriptor_t* descriptor, const std::string& name,
         int history_depth = 1);
  /// Takes up to @p max samples into caller-owned buffers. @return the count or a negative code.
  dds_return_t Take(T* samples, dds_sample_info_t* infos, int max) noexcept;
  /// Takes up to @p max samples as loans from Cyclone (for types with sequences); the caller
  /// hands them back with ReturnLoan(). @return the count or a negative code.
  dds_return_t TakeLoan(void** samples, dds_sample_info_t* infos, int max) noexcept {
    for (int i = 0; i < max; ++i) samples[i] = nullptr;
    return dds_take(reader_.get(), samples, infos, static_cast<size_t>(max),
                    static_cast<uint32_t>(max));
  }
  /// Returns @p count loaned samples.
  void ReturnLoan(void** samples, int count) noexcept {
    dds_return_loan(reader_.get(), samples, count);
  }
  dds_entity_t get() const noexcept { return reader_.get(); }

 private:
  Entity topic_;
  Entity reader_;
};

/// Which end of a topic a QoS is for.
enum class Endpoint { kTopic, kWriter, kReader };

/// The QoS of real-time topics: best-effort, KEEP_LAST @p depth. Writers offer destination
/// order by source timestamp; readers and topics ask for the default, by reception, so that a
/// standard writer of another vendor (Fast DDS 2.x writes by reception only) matches. The
/// receivers order samples themselves: old and duplicate sequence numbers are dropped
/// (link::PeerSequenceTracker). The caller deletes the QoS.
dds_qos_t* CreateRealtimeQos(Endpoint endpoint, int depth = 1);

}  // namespace hapnet::dds
