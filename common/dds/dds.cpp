#include "hapnet/dds/dds.hpp"

#include <filesystem>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#include "hapnet.h"

namespace hapnet::dds {

dds_return_t Check(dds_return_t rc, const std::string& what) {
  if (rc < 0) throw DdsError(what + ": " + dds_strretcode(rc));
  return rc;
}

Entity& Entity::operator=(Entity&& other) noexcept {
  if (this != &other) {
    if (handle_ > 0) dds_delete(handle_);
    handle_ = other.handle_;
    other.handle_ = 0;
  }
  return *this;
}

Entity::~Entity() {
  if (handle_ > 0) dds_delete(handle_);
}

dds_qos_t* CreateRealtimeQos(Endpoint endpoint, int depth) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, depth);
  dds_qset_destination_order(qos, endpoint == Endpoint::kWriter
                                      ? DDS_DESTINATIONORDER_BY_SOURCE_TIMESTAMP
                                      : DDS_DESTINATIONORDER_BY_RECEPTION_TIMESTAMP);
  return qos;
}

Participant::Participant(const DdsSettings& settings) : settings_(settings) {
  if (settings.domain < 0 || settings.domain > 230) {
    throw DdsError("DDS domain " + std::to_string(settings.domain) + " is outside 0..230");
  }
  if (!settings.config_file.empty()) {
    if (!std::filesystem::exists(settings.config_file)) {
      throw DdsError("Cyclone DDS config file " + settings.config_file + " does not exist");
    }
    const std::string uri = "file://" + std::filesystem::absolute(settings.config_file).string();
    const dds_entity_t d =
        dds_create_domain(static_cast<dds_domainid_t>(settings.domain), uri.c_str());
    // A domain already created in this process (several participants in one test) is fine.
    if (d < 0 && d != DDS_RETCODE_PRECONDITION_NOT_MET) {
      Check(d, "creating DDS domain " + std::to_string(settings.domain) + " from " + uri);
    }
    if (d > 0) domain_ = Entity(d);
  }
  if (settings.security.enabled) VerifyCredentials(settings.security);
  dds_qos_t* qos = dds_create_qos();
  if (settings.security.enabled) SetSecurityQos(settings.security, qos);
  const dds_entity_t p =
      dds_create_participant(static_cast<dds_domainid_t>(settings.domain), qos, nullptr);
  dds_delete_qos(qos);
  std::string what = "creating DDS participant on domain " + std::to_string(settings.domain);
  if (settings.security.enabled) {
    what += " with DDS Security (identity " + settings.security.identity_certificate +
            ", permissions " + settings.security.permissions +
            "; Cyclone's messages above say which check failed)";
  }
  participant_ = Entity(Check(p, what));
}

std::string WireTopicName(const DdsSettings& settings, const std::string& name) {
  return (settings.ros2_naming ? "rt/" : "") + settings.topic_prefix + name;
}

std::string WireTypeName(const DdsSettings& settings, const std::string& idl_name) {
  if (!settings.ros2_naming) return idl_name;
  const std::size_t last = idl_name.rfind("::");
  if (last == std::string::npos) return idl_name + "_";
  return idl_name.substr(0, last) + "::dds_::" + idl_name.substr(last + 2) + "_";
}

namespace {

/// A copy of @p d with the ROS 2 type name; kept for the life of the process (Cyclone keeps
/// the pointer). Set-up only, from one thread at a time.
const dds_topic_descriptor_t* Ros2Descriptor(const dds_topic_descriptor_t* d,
                                             const DdsSettings& s) {
  static std::mutex mu;
  static std::vector<std::pair<const dds_topic_descriptor_t*,
                               std::unique_ptr<std::pair<dds_topic_descriptor_t, std::string>>>>
      copies;
  std::lock_guard<std::mutex> lock(mu);
  for (auto& [from, copy] : copies) {
    if (from == d) return &copy->first;
  }
  auto copy = std::make_unique<std::pair<dds_topic_descriptor_t, std::string>>(
      *d, WireTypeName(s, d->m_typename));
  copy->first.m_typename = copy->second.c_str();
  copies.emplace_back(d, std::move(copy));
  return &copies.back().second->first;
}

}  // namespace

Entity CreateTopic(const Participant& p, const dds_topic_descriptor_t* descriptor,
                   const std::string& name, const dds_qos_t* qos) {
  const std::string full = WireTopicName(p.settings(), name);
  if (p.settings().ros2_naming) descriptor = Ros2Descriptor(descriptor, p.settings());
  const dds_entity_t t = dds_create_topic(p.get(), descriptor, full.c_str(), qos, nullptr);
  return Entity(Check(t, "creating DDS topic " + full));
}

Entity CreateTopic(const Participant& p, const dds_topic_descriptor_t* descriptor,
                   const std::string& name) {
  dds_qos_t* qos = CreateRealtimeQos(Endpoint::kTopic);
  Entity t;
  try {
    t = CreateTopic(p, descriptor, name, qos);
  } catch (...) {
    dds_delete_qos(qos);
    throw;
  }
  dds_delete_qos(qos);
  return t;
}

template <class T>
Writer<T>::Writer(const Participant& p, const dds_topic_descriptor_t* descriptor,
                  const std::string& name)
    : topic_(CreateTopic(p, descriptor, name)) {
  dds_qos_t* qos = CreateRealtimeQos(Endpoint::kWriter);
  const dds_entity_t w = dds_create_writer(p.get(), topic_.get(), qos, nullptr);
  dds_delete_qos(qos);
  writer_ = Entity(Check(w, "creating DDS writer on " + WireTopicName(p.settings(), name)));
}

template <class T>
int Writer<T>::MatchedReaders() const noexcept {
  dds_publication_matched_status_t st;
  const dds_return_t rc = dds_get_publication_matched_status(writer_.get(), &st);
  return rc < 0 ? rc : static_cast<int>(st.current_count);
}

template <class T>
Reader<T>::Reader(const Participant& p, const dds_topic_descriptor_t* descriptor,
                  const std::string& name, int history_depth)
    : topic_(CreateTopic(p, descriptor, name)) {
  dds_qos_t* qos = CreateRealtimeQos(Endpoint::kReader, history_depth);
  const dds_entity_t r = dds_create_reader(p.get(), topic_.get(), qos, nullptr);
  dds_delete_qos(qos);
  reader_ = Entity(Check(r, "creating DDS reader on " + WireTopicName(p.settings(), name)));
}

template <class T>
dds_return_t Reader<T>::Take(T* samples, dds_sample_info_t* infos, int max) noexcept {
  void* ptrs[64];
  const int n = max < 64 ? max : 64;
  for (int i = 0; i < n; ++i) ptrs[i] = &samples[i];
  return dds_take(reader_.get(), ptrs, infos, static_cast<size_t>(n), static_cast<uint32_t>(n));
}

template class Writer<hapnet_msg_StateSample>;
template class Reader<hapnet_msg_StateSample>;
template class Writer<hapnet_msg_ModesSample>;
template class Reader<hapnet_msg_ModesSample>;
template class Writer<hapnet_msg_LatencyProbe>;
template class Reader<hapnet_msg_LatencyProbe>;

}  // namespace hapnet::dds
