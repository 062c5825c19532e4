// Fast DDS behind kvp_dds: participants, topics, QoS, and the conversions
// between the fastddsgen types (namespace kvp, generated from api/kvp.idl)
// and the plain samples of types.h (namespace kvp::dds).

#include "dds/dds.h"

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "dds/participant_impl.h"
#include "kvp_idl/kvp.h"
#include "kvp_idl/kvpPubSubTypes.h"

namespace fdds = eprosima::fastdds::dds;

namespace kvp::dds {

std::uint64_t nowNs() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
          .count());
}

const char* toString(CommandState state) {
  switch (state) {
    case CommandState::kAccepted: return "ACCEPTED";
    case CommandState::kExecuting: return "EXECUTING";
    case CommandState::kSucceeded: return "SUCCEEDED";
    case CommandState::kFailed: return "FAILED";
    case CommandState::kRejected: return "REJECTED";
  }
  return "?";
}

namespace {

// --- conversions ------------------------------------------------------------

::kvp::JointState toWire(const JointState& s) {
  ::kvp::JointState w;
  w.robot(s.robot);
  w.names(s.names);
  w.positions(s.positions);
  w.velocities(s.velocities);
  w.stamp_ns(s.stamp_ns);
  return w;
}
JointState fromWire(const ::kvp::JointState& w) {
  return {w.robot(), w.names(), w.positions(), w.velocities(), w.stamp_ns()};
}

::kvp::JointTrajectory toWire(const JointTrajectory& s) {
  ::kvp::JointTrajectory w;
  w.robot(s.robot);
  w.command_id(s.command_id);
  w.names(s.names);
  std::vector<::kvp::TrajectoryPoint> points;
  points.reserve(s.points.size());
  for (const TrajectoryPoint& p : s.points) {
    ::kvp::TrajectoryPoint wp;
    wp.positions(p.positions);
    wp.velocities(p.velocities);
    wp.accelerations(p.accelerations);
    wp.time_from_start(p.time_from_start);
    points.push_back(std::move(wp));
  }
  w.points(std::move(points));
  return w;
}
JointTrajectory fromWire(const ::kvp::JointTrajectory& w) {
  JointTrajectory s{w.robot(), w.command_id(), w.names(), {}};
  s.points.reserve(w.points().size());
  for (const ::kvp::TrajectoryPoint& p : w.points())
    s.points.push_back({p.positions(), p.velocities(), p.accelerations(), p.time_from_start()});
  return s;
}

::kvp::GripperCommand toWire(const GripperCommand& s) {
  ::kvp::GripperCommand w;
  w.robot(s.robot);
  w.command_id(s.command_id);
  w.close(s.close);
  return w;
}
GripperCommand fromWire(const ::kvp::GripperCommand& w) { return {w.robot(), w.command_id(), w.close()}; }

::kvp::CommandStatus toWire(const CommandStatus& s) {
  ::kvp::CommandStatus w;
  w.robot(s.robot);
  w.command_id(s.command_id);
  w.state(static_cast<::kvp::CommandState>(static_cast<std::uint32_t>(s.state)));
  w.progress(s.progress);
  w.message(s.message);
  w.stamp_ns(s.stamp_ns);
  return w;
}
CommandStatus fromWire(const ::kvp::CommandStatus& w) {
  CommandStatus s{w.robot(), w.command_id(), CommandState::kFailed, w.progress(), w.message(), w.stamp_ns()};
  const auto raw = static_cast<std::uint32_t>(w.state());
  if (raw <= static_cast<std::uint32_t>(CommandState::kRejected))
    s.state = static_cast<CommandState>(raw);
  else
    s.message = "unknown CommandState " + std::to_string(raw) + (w.message().empty() ? "" : ": " + w.message());
  return s;
}

::kvp::Detections toWire(const Detections& s) {
  ::kvp::Detections w;
  w.sensor(s.sensor);
  w.stamp_ns(s.stamp_ns);
  std::vector<::kvp::Detection> objects;
  for (const Detection& d : s.objects) {
    ::kvp::Detection wd;
    wd.object(d.object);
    wd.type(d.type);
    ::kvp::Pose p;
    p.x(d.pose.x);
    p.y(d.pose.y);
    p.z(d.pose.z);
    p.qx(d.pose.qx);
    p.qy(d.pose.qy);
    p.qz(d.pose.qz);
    p.qw(d.pose.qw);
    wd.pose(p);
    std::vector<::kvp::Attribute> attributes;
    for (const Attribute& a : d.attributes) {
      ::kvp::Attribute wa;
      wa.name(a.name);
      wa.value(a.value);
      attributes.push_back(std::move(wa));
    }
    wd.attributes(std::move(attributes));
    wd.confidence(d.confidence);
    objects.push_back(std::move(wd));
  }
  w.objects(std::move(objects));
  return w;
}
Detections fromWire(const ::kvp::Detections& w) {
  Detections s{w.sensor(), {}, w.stamp_ns()};
  for (const ::kvp::Detection& wd : w.objects()) {
    Detection d;
    d.object = wd.object();
    d.type = wd.type();
    const ::kvp::Pose& p = wd.pose();
    d.pose = {p.x(), p.y(), p.z(), p.qx(), p.qy(), p.qz(), p.qw()};
    for (const ::kvp::Attribute& a : wd.attributes()) d.attributes.push_back({a.name(), a.value()});
    d.confidence = wd.confidence();
    s.objects.push_back(std::move(d));
  }
  return s;
}

::kvp::SenseRequest toWire(const SenseRequest& s) {
  ::kvp::SenseRequest w;
  w.request_id(s.request_id);
  w.fluent(s.fluent);
  return w;
}
SenseRequest fromWire(const ::kvp::SenseRequest& w) { return {w.request_id(), w.fluent()}; }

::kvp::SenseResult toWire(const SenseResult& s) {
  ::kvp::SenseResult w;
  w.request_id(s.request_id);
  w.fluent(s.fluent);
  w.value(s.value);
  w.confidence(s.confidence);
  return w;
}
SenseResult fromWire(const ::kvp::SenseResult& w) { return {w.request_id(), w.fluent(), w.value(), w.confidence()}; }

// --- sample type -> topic, wire type, type support ---------------------------

template <class T>
struct Traits;
#define KVP_DDS_TRAITS(Plain, Topic, Reliable)  \
  template <>                                   \
  struct Traits<Plain> {                        \
    using Wire = ::kvp::Plain;                  \
    using Support = ::kvp::Plain##PubSubType;   \
    static constexpr const char* topic = Topic; \
    static constexpr bool reliable = Reliable;  \
  };
KVP_DDS_TRAITS(JointState, kStateTopic, false)
KVP_DDS_TRAITS(JointTrajectory, kTrajectoryTopic, true)
KVP_DDS_TRAITS(GripperCommand, kGripperTopic, true)
KVP_DDS_TRAITS(CommandStatus, kStatusTopic, true)
KVP_DDS_TRAITS(Detections, kDetectionsTopic, true)
KVP_DDS_TRAITS(SenseRequest, kSenseRequestTopic, true)
KVP_DDS_TRAITS(SenseResult, kSenseResultTopic, true)
#undef KVP_DDS_TRAITS

// History depth per instance (robot/sensor): state is a stream where only the
// newest matters; commands and answers must not be overwritten by a burst.
constexpr int kStateDepth = 4;
constexpr int kReliableDepth = 64;

// Resource limits (not part of matching): kMaxInstances instances of
// `depth` samples each.
void setLimits(fdds::ResourceLimitsQosPolicy& limits, int depth) {
  limits.max_instances = kMaxInstances;
  limits.max_samples_per_instance = depth;
  limits.max_samples = kMaxInstances * depth;
}

// What writers and readers of T agree on: reliability by the type, volatile,
// keep-last with the type's depth, and the instance limits.
template <class T, class Qos>
void setCommonQos(Qos& qos) {
  qos.reliability().kind = Traits<T>::reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
  qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = Traits<T>::reliable ? kReliableDepth : kStateDepth;
  setLimits(qos.resource_limits(), qos.history().depth);
}

template <class T>
fdds::DataWriterQos writerQos(const fdds::Publisher& publisher) {
  fdds::DataWriterQos qos;
  publisher.get_default_datawriter_qos(qos);
  setCommonQos<T>(qos);
  // A reader may match a little after the writer matched it (discovery is
  // not symmetric in time): a short heartbeat period gets it the samples it
  // missed within ~100 ms instead of Fast DDS's default 3 s. Writer side
  // only, so it changes nothing in matching.
  if (Traits<T>::reliable)
    qos.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100000000);
  return qos;
}

template <class T>
fdds::DataReaderQos readerQos(const fdds::Subscriber& subscriber) {
  fdds::DataReaderQos qos;
  subscriber.get_default_datareader_qos(qos);
  setCommonQos<T>(qos);
  // Deadline and liveliness stay at their defaults (infinite, automatic with
  // an infinite lease): a reader asking for more would not match a default
  // writer.
  return qos;
}

bool waitFor(const std::atomic<int>& value, int count, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (value.load() < count) {
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

}  // namespace

template <class T>
const char* topicName() {
  return Traits<T>::topic;
}
template <class T>
bool topicReliable() {
  return Traits<T>::reliable;
}

// --- participant -------------------------------------------------------------

Transport ddsTransport() {
  const char* given = std::getenv("KVP_DDS_TRANSPORT");
  const std::string t = given ? given : "";
  if (t.empty()) return std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE") ? Transport::kProfile : Transport::kUdp;
  if (t == "udp") return Transport::kUdp;
  if (t == "shm") return Transport::kShm;
  if (t == "profile") return Transport::kProfile;
  throw ValidationError("KVP_DDS_TRANSPORT is '" + t + "': expected udp, shm or profile");
}

fdds::Topic* Participant::Impl::topic(const std::string& name, fdds::TopicDataType* support) {
  fdds::TypeSupport type(support);
  std::lock_guard lock(mutex);
  auto it = topics.find(name);
  if (it != topics.end()) return it->second;
  if (!participant->find_type(type.get_type_name()).get() &&
      type.register_type(participant) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
    throw DdsError(std::string("DDS: cannot register type ") + type.get_type_name());
  fdds::Topic* t = participant->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (!t) throw DdsError("DDS: cannot create topic " + name);
  topics.emplace(name, t);
  return t;
}

Participant::Participant(int domain_id, const std::string& name) : domain_id_(domain_id) {
  if (domain_id < 0 || domain_id > kMaxDomainId)
    throw ValidationError("DDS domain id " + std::to_string(domain_id) + " is outside [0, " +
                          std::to_string(kMaxDomainId) + "]");
  const Transport transport = ddsTransport();
  impl_ = std::make_unique<Impl>();
  fdds::DomainParticipantQos qos = fdds::PARTICIPANT_QOS_DEFAULT;
  qos.name(name);
  if (transport == Transport::kUdp) {
    // Fast DDS's built-in transports add shared memory, whose segments in
    // /dev/shm outlive a process that is killed: UDPv4 alone leaves nothing.
    qos.transport().use_builtin_transports = false;
    qos.transport().user_transports.push_back(std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>());
  }
  impl_->participant =
      fdds::DomainParticipantFactory::get_instance()->create_participant(static_cast<fdds::DomainId_t>(domain_id), qos);
  if (!impl_->participant) throw DdsError("DDS: cannot create a participant on domain " + std::to_string(domain_id));
  impl_->publisher = impl_->participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  impl_->subscriber = impl_->participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (!impl_->publisher || !impl_->subscriber) {
    fdds::DomainParticipantFactory::get_instance()->delete_participant(impl_->participant);
    throw DdsError("DDS: cannot create a publisher and subscriber on domain " + std::to_string(domain_id));
  }
}

Participant::~Participant() {
  // Writers and readers delete their own entities; whatever is left (topics,
  // publisher, subscriber) goes with the participant.
  impl_->participant->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(impl_->participant);
}

// --- writer --------------------------------------------------------------------

template <class T>
struct Writer<T>::Impl : public fdds::DataWriterListener {
  Participant::Impl* participant = nullptr;
  fdds::DataWriter* writer = nullptr;
  std::atomic<int> matched{0};
  std::mutex mutex;

  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& info) override {
    matched.store(info.current_count);
  }
};

template <class T>
Writer<T>::Writer(Participant& participant) : impl_(std::make_unique<Impl>()) {
  Participant::Impl& p = participant.impl();
  impl_->participant = &p;
  fdds::Topic* topic = p.topic(Traits<T>::topic, new typename Traits<T>::Support());
  impl_->writer = p.publisher->create_datawriter(topic, writerQos<T>(*p.publisher), impl_.get());
  if (!impl_->writer) throw DdsError(std::string("DDS: cannot create a writer on ") + Traits<T>::topic);
}

template <class T>
Writer<T>::~Writer() {
  impl_->participant->publisher->delete_datawriter(impl_->writer);
}

template <class T>
void Writer<T>::write(const T& sample) {
  typename Traits<T>::Wire wire = toWire(sample);
  std::lock_guard lock(impl_->mutex);
  if (!impl_->writer->write(&wire)) throw DdsError(std::string("DDS: write to ") + Traits<T>::topic + " failed");
}

template <class T>
int Writer<T>::matched() const {
  return impl_->matched.load();
}

template <class T>
bool Writer<T>::waitForMatch(int count, std::chrono::milliseconds timeout) const {
  return waitFor(impl_->matched, count, timeout);
}

// --- reader --------------------------------------------------------------------

// A reader whose kMaxInstances instances are all taken rejects every
// sample of a new one, for as long as the writers of the old ones live (Fast
// DDS 2.9 neither reuses an instance with no samples left nor reports the
// rejection): a flood of names from one participant that stays would lock
// every later robot out. So a reader that has seen kMaxInstances instances,
// some of them silent for kSilentAfter, is renewed — a fresh DataReader with
// no instances, then the old one deleted — at most once per kRenewInterval;
// live writers are heard again at their next sample. While every instance
// is busy (a flood that goes on) it is not: the robots it already has keep
// their places.
constexpr std::chrono::milliseconds kRenewInterval{2000};
constexpr std::chrono::milliseconds kSilentAfter{2000};

template <class T>
struct Reader<T>::Impl : public fdds::DataReaderListener {
  Participant::Impl* participant = nullptr;
  fdds::Topic* topic = nullptr;
  Callback callback;
  std::atomic<int> matched{0};
  std::atomic<std::int64_t> renewals{0};
  mutable std::mutex mutex;  // guards reader, seen, stopping, overlap, delivered
  fdds::DataReader* reader = nullptr;
  bool stopping = false;
  // While a renewal has both readers matched, each sample may come through
  // both: what was delivered (writer, sequence number) is kept then, and a
  // sample is delivered once. Callbacks run one at a time (deliver_mutex).
  bool overlap = false;
  std::set<std::pair<eprosima::fastrtps::rtps::GUID_t, eprosima::fastrtps::rtps::SequenceNumber_t>> delivered;
  std::mutex deliver_mutex;
  // Instances delivered since the reader was made, and when last.
  std::map<fdds::InstanceHandle_t, std::chrono::steady_clock::time_point> seen;
  std::condition_variable wake;
  std::thread renewer;

  // Notes a sample from reader `r`; false when it was delivered already
  // (through the other reader, during a renewal).
  bool heard(fdds::DataReader* r, const fdds::SampleInfo& info) {
    const auto now = std::chrono::steady_clock::now();
    std::lock_guard lock(mutex);
    if (r == reader) seen[info.instance_handle] = now;
    if (!overlap) return true;
    return delivered.emplace(info.sample_identity.writer_guid(), info.sample_identity.sequence_number()).second;
  }

  // With mutex held: the current reader is full and holds an instance
  // silent for kSilentAfter.
  bool fullAndStale() const {
    if (seen.size() < static_cast<std::size_t>(kMaxInstances)) return false;
    const auto now = std::chrono::steady_clock::now();
    return std::any_of(seen.begin(), seen.end(), [&](const auto& e) { return now - e.second > kSilentAfter; });
  }

  void on_subscription_matched(fdds::DataReader* r, const fdds::SubscriptionMatchedStatus& info) override {
    std::lock_guard lock(mutex);
    if (r == reader) matched.store(info.current_count);
  }

  void renewLoop() {
    std::unique_lock lock(mutex);
    while (true) {
      // A full reader rejects new instances without a word: look every 500 ms.
      if (wake.wait_for(lock, std::chrono::milliseconds(500), [&] { return stopping; })) return;
      if (!fullAndStale()) continue;
      // Fast DDS calls, with the lock released: callbacks take it.
      overlap = true;
      lock.unlock();
      fdds::DataReader* fresh =
          participant->subscriber->create_datareader(topic, readerQos<T>(*participant->subscriber), this);
      lock.lock();
      if (fresh && stopping) {
        overlap = false;
        lock.unlock();
        fresh->set_listener(nullptr);
        participant->subscriber->delete_datareader(fresh);
        return;
      }
      if (fresh) {
        fdds::DataReader* old = reader;
        reader = fresh;
        seen.clear();
        ++renewals;
        lock.unlock();
        // Both take samples until the fresh one has matched the writers the
        // old one had (or 2 s have passed), so that no command status is
        // lost in between.
        auto writers = [](fdds::DataReader* r) {
          fdds::SubscriptionMatchedStatus status;
          r->get_subscription_matched_status(status);
          return status.current_count;
        };
        const int had = writers(old);
        for (int i = 0; i < 200 && writers(fresh) < had; ++i)
          std::this_thread::sleep_for(std::chrono::milliseconds(10));
        old->set_listener(nullptr);
        participant->subscriber->delete_datareader(old);
        matched.store(writers(fresh));
        lock.lock();
      }
      overlap = false;
      delivered.clear();
      if (wake.wait_for(lock, kRenewInterval, [&] { return stopping; })) return;
    }
  }

  void on_data_available(fdds::DataReader* r) override {
    typename Traits<T>::Wire wire;
    fdds::SampleInfo info;
    while (r->take_next_sample(&wire, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!heard(r, info) || !info.valid_data) continue;
      try {
        std::lock_guard one_at_a_time(deliver_mutex);
        callback(fromWire(wire));
      } catch (...) {
        // Documented: a throwing callback loses that sample only.
      }
    }
  }
};

template <class T>
Reader<T>::Reader(Participant& participant, Callback on_sample) : impl_(std::make_unique<Impl>()) {
  if (!on_sample) throw ValidationError(std::string("DDS reader on ") + Traits<T>::topic + ": no callback");
  Participant::Impl& p = participant.impl();
  impl_->participant = &p;
  impl_->callback = std::move(on_sample);
  impl_->topic = p.topic(Traits<T>::topic, new typename Traits<T>::Support());
  // The listener may hear of a match before create_datareader returns: the
  // reader is set under the mutex its callbacks read it under, and the
  // match count read once it is.
  fdds::DataReader* made = p.subscriber->create_datareader(impl_->topic, readerQos<T>(*p.subscriber), impl_.get());
  if (!made) throw DdsError(std::string("DDS: cannot create a reader on ") + Traits<T>::topic);
  {
    std::lock_guard lock(impl_->mutex);
    impl_->reader = made;
  }
  fdds::SubscriptionMatchedStatus status;
  made->get_subscription_matched_status(status);
  impl_->matched.store(status.current_count);
  impl_->renewer = std::thread([impl = impl_.get()] { impl->renewLoop(); });
}

template <class T>
Reader<T>::~Reader() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->wake.notify_all();
  impl_->renewer.join();
  // Detach the listener first so no callback runs into a dying Impl.
  impl_->reader->set_listener(nullptr);
  impl_->participant->subscriber->delete_datareader(impl_->reader);
}

template <class T>
std::int64_t Reader<T>::renewals() const {
  return impl_->renewals.load();
}

template <class T>
std::size_t Reader<T>::instances() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->seen.size();
}

template <class T>
int Reader<T>::matched() const {
  return impl_->matched.load();
}

template <class T>
bool Reader<T>::waitForMatch(int count, std::chrono::milliseconds timeout) const {
  return waitFor(impl_->matched, count, timeout);
}

#define KVP_DDS_INSTANTIATE(T)         \
  template const char* topicName<T>(); \
  template bool topicReliable<T>();    \
  template class Writer<T>;            \
  template class Reader<T>;
KVP_DDS_INSTANTIATE(JointState)
KVP_DDS_INSTANTIATE(JointTrajectory)
KVP_DDS_INSTANTIATE(GripperCommand)
KVP_DDS_INSTANTIATE(CommandStatus)
KVP_DDS_INSTANTIATE(Detections)
KVP_DDS_INSTANTIATE(SenseRequest)
KVP_DDS_INSTANTIATE(SenseResult)
#undef KVP_DDS_INSTANTIATE

}  // namespace kvp::dds
