#pragma once
// kvp_dds: the KVP DDS topics over Fast DDS, shared by kvp-server (the bridge
// to engine/execution) and libkvpdriver. One Participant per DDS domain id;
// Writer<T> and Reader<T> bind each sample type of types.h to its topic with
// the QoS of docs/dds.md:
//
//   kvp/robot/state        JointState       BEST_EFFORT
//   kvp/robot/trajectory   JointTrajectory  RELIABLE
//   kvp/robot/gripper      GripperCommand   RELIABLE
//   kvp/robot/status       CommandStatus    RELIABLE
//   kvp/vision/detections  Detections       RELIABLE
//   kvp/sense/request      SenseRequest     RELIABLE
//   kvp/sense/result       SenseResult      RELIABLE
//
// all VOLATILE, KEEP_LAST history, no deadline and no liveliness lease, so a
// reader matches any writer that keeps the DDS defaults (staleness is judged
// from arrival times, not by DDS).
//
// Errors: kvp::dds::DdsError (a kvp::Error, code kIo) when Fast DDS refuses
// to create an entity or to write; kvp::ValidationError for a bad domain id.

#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include "core/error.h"
#include "dds/types.h"

namespace kvp::dds {

inline constexpr const char* kStateTopic = "kvp/robot/state";
inline constexpr const char* kTrajectoryTopic = "kvp/robot/trajectory";
inline constexpr const char* kGripperTopic = "kvp/robot/gripper";
inline constexpr const char* kStatusTopic = "kvp/robot/status";
inline constexpr const char* kDetectionsTopic = "kvp/vision/detections";
inline constexpr const char* kSenseRequestTopic = "kvp/sense/request";
inline constexpr const char* kSenseResultTopic = "kvp/sense/result";

// Largest DDS domain id the RTPS port mapping allows with default settings.
inline constexpr int kMaxDomainId = 232;
// Instances (robots, sensors: the topics' keys) each reader and writer
// keeps, stated rather than left at Fast DDS's default of 10, which would
// cap a server at 10 robots. The server's world model has its own, smaller
// bounds (server/dds_bridge.h).
inline constexpr int kMaxInstances = 256;

class DdsError : public Error {
 public:
  explicit DdsError(std::string message) : Error(ErrorCode::kIo, std::move(message)) {}
};

// The topic of a sample type and whether it is RELIABLE (else BEST_EFFORT).
template <class T>
const char* topicName();
template <class T>
bool topicReliable();

// How participants talk (environment variable KVP_DDS_TRANSPORT):
//   udp      UDPv4 only (the default): nothing is left in /dev/shm by a
//            process that is killed;
//   shm      Fast DDS's built-in transports, shared memory and UDPv4 (faster
//            between processes of one host; a killed process leaves its
//            segments in /dev/shm);
//   profile  whatever the XML profile in FASTRTPS_DEFAULT_PROFILES_FILE says
//            (the default when that variable is set).
// @throws kvp::ValidationError for another value.
enum class Transport { kUdp, kShm, kProfile };
Transport ddsTransport();

// One DDS domain participant. Not copyable; outlives its writers and readers.
class Participant {
 public:
  // Its transport is ddsTransport()'s.
  // @throws kvp::ValidationError if domain_id is outside [0, kMaxDomainId]
  //   or KVP_DDS_TRANSPORT is not one of its values; DdsError if Fast DDS
  //   cannot create the participant.
  explicit Participant(int domain_id, const std::string& name = "kvp");
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  int domainId() const { return domain_id_; }

  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  int domain_id_;
  std::unique_ptr<Impl> impl_;
};

// Publishes samples of T on topicName<T>(). Thread-safe.
template <class T>
class Writer {
 public:
  // @throws DdsError
  explicit Writer(Participant& participant);
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // @throws DdsError if Fast DDS refuses the sample.
  void write(const T& sample);
  // Readers currently matched.
  int matched() const;
  // Waits until at least `count` readers are matched; false on timeout.
  bool waitForMatch(int count, std::chrono::milliseconds timeout) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Receives samples of T from topicName<T>(). `on_sample` runs on a Fast DDS
// thread, one sample at a time per reader; it must not throw (an exception
// is caught and dropped) and should return quickly.
template <class T>
class Reader {
 public:
  using Callback = std::function<void(const T&)>;
  // @throws DdsError
  Reader(Participant& participant, Callback on_sample);
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  int matched() const;
  bool waitForMatch(int count, std::chrono::milliseconds timeout) const;
  // How often the reader was renewed because a new instance was rejected
  // for the instance limit (kMaxInstances, docs/dds.md).
  std::int64_t renewals() const;
  // Instances (robots, sensors) heard since the DataReader was made (or
  // last renewed): at kMaxInstances it takes no new one.
  std::size_t instances() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace kvp::dds
