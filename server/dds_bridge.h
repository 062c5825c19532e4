#pragma once
// DdsBridge: kvp-server's side of the DDS contract (docs/dds.md). It
// implements execution::RobotPort and execution::VisionPort over kvp_dds and
// keeps the world model DDS reports: each robot's latest joint state (and
// whether it is live), each object vision has seen (pose, attributes).
//
// Received samples are validated (dds/validate.h); malformed ones are
// dropped and counted (invalidSamples()). Staleness is judged from arrival
// times (steady clock), never from DDS QoS. Thread-safe: DDS threads write,
// any thread reads.
//
// Memory is bounded: the bridge keeps a status only for a command it sent
// itself, and only for the latest kKeptCommands commands per robot — when a
// new command would exceed that, the oldest one with a terminal status
// (SUCCEEDED, FAILED, REJECTED) goes, or, if every kept command is still
// pending, the oldest pending one. Sense results likewise: only for the
// latest kKeptSenseRequests requests it sent. A status or result for anything
// else (another server's command, one forgotten) is ignored. The world model
// is keyed by names other processes choose, so it is bounded too: at most
// kMaxRobots robots and kMaxObjects objects (kMaxObjectAttributes attribute
// names each). A state sample of a robot beyond the first kMaxRobots, a
// detection of an object beyond the first kMaxObjects, and a new attribute
// name beyond the limit are dropped and counted (droppedSamples()), with one
// warning per kDropLogInterval at most; the robots and objects already
// known keep updating. A full table makes room by forgetting its stalest
// entry once that has gone silent: a robot not live (and never commanded by
// this bridge), an object not seen for `forget_objects_after`. A flood of
// names that stops thus locks no new robot or object out for longer than
// that (forgottenEntries() counts them); one that goes on is dropped.
//
// Profiles (kvp-server --dds-profile): with kKvp, robots speak KVP's topics
// (kvp/robot/*); with kRos2, each robot of the scene (setRos2Robots with
// ros2::sceneEndpoints) is a ROS
// 2 robot reached through kvp_ros2 (client/ros2/ros2.h, docs/ros2.md): its
// joint states, its trajectory controller's FollowJointTrajectory action (or
// topic) and its gripper. Their samples go into the same world model and
// command statuses, so the executor sees no difference. Vision stays on
// KVP's topics in both.

#include <atomic>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "dds/dds.h"
#include "execution/ports.h"
#include "ros2/ros2.h"

namespace kvp::server {

enum class DdsProfile { kKvp, kRos2 };
// "kvp" / "ros2". @throws kvp::ValidationError for another name.
DdsProfile ddsProfile(const std::string& name);

struct RobotInfo {
  std::string robot;
  std::vector<std::string> names;
  std::vector<double> positions, velocities;
  std::uint64_t stamp_ns = 0;  // the driver's stamp
  double age = 0.0;            // s since the latest sample arrived
  bool live = false;           // age <= live_timeout
  std::int64_t samples = 0;
};

struct ObjectInfo {
  std::string object, type, sensor;
  dds::Pose pose;
  double confidence = 0.0;
  std::map<std::string, std::string> attributes;
  double age = 0.0;  // s since last detected
};

class DdsBridge : public execution::RobotPort, public execution::VisionPort {
 public:
  static constexpr std::size_t kKeptCommands = 64;       // per robot
  static constexpr std::size_t kKeptSenseRequests = 64;  // in all
  static constexpr std::size_t kMaxRobots = 64;
  static constexpr std::size_t kMaxObjects = 1024;
  static constexpr std::size_t kMaxObjectAttributes = 64;  // names per object
  static constexpr double kDropLogInterval = 10.0;         // s

  // `live_timeout`: s without state after which a robot is not live (robots()).
  // `forget_objects_after`: s unseen after which an object may make room.
  // @throws kvp::ValidationError (domain id, timeouts), kvp::dds::DdsError.
  explicit DdsBridge(int domain_id, double live_timeout = 0.5, double forget_objects_after = 60.0,
                     DdsProfile profile = DdsProfile::kKvp);
  ~DdsBridge() override;

  DdsProfile profile() const { return profile_; }
  // With kRos2: the robots to reach, each with its endpoints; a robot whose
  // endpoints are unchanged keeps its connection, one no longer named is
  // dropped. Ignored with kKvp. @throws kvp::ValidationError (a bad name),
  // kvp::dds::DdsError.
  void setRos2Robots(const std::vector<ros2::RobotEndpoints>& robots);

  // Called (on a DDS thread, outside the bridge's lock) for every valid
  // detection; `first` when the object had not been seen before.
  void onDetection(std::function<void(const ObjectInfo& object, bool first)> handler);

  // --- execution::RobotPort
  std::vector<std::string> robots() const override;  // every robot heard from
  std::optional<execution::RobotState> state(const std::string& robot) const override;
  void sendTrajectory(const execution::TrajectoryCommand& command) override;
  void sendGripper(const execution::GripperCommand& command) override;
  std::optional<execution::CommandStatus> status(const std::string& robot,
                                                 const std::string& command_id) const override;
  // --- execution::VisionPort
  std::optional<execution::SensedValue> attribute(const std::string& object, const std::string& name) const override;
  std::vector<std::string> objects() const override;
  void requestSense(const std::string& request_id, const std::string& fluent) override;
  std::optional<execution::SensedValue> senseResult(const std::string& request_id) const override;

  // --- world model (GET /v1/robots, GET /v1/knowledge)
  std::vector<RobotInfo> robotInfo() const;
  std::vector<ObjectInfo> objectInfo() const;

  // True once the trajectory and gripper writers have `count` matched
  // readers (kRos2: once `count` robots' controllers can be reached).
  bool waitForDrivers(int count, std::chrono::milliseconds timeout) const;
  // True once the sense request writer has `count` matched readers.
  bool waitForVision(int count, std::chrono::milliseconds timeout) const;

  std::int64_t invalidSamples() const { return invalid_.load(); }
  // Samples (state samples, detected objects, attributes) dropped by the
  // bounds above.
  std::int64_t droppedSamples() const { return dropped_.load(); }
  // Robots and objects forgotten to make room for new ones.
  std::int64_t forgottenEntries() const { return forgotten_.load(); }
  // DDS readers renewed because their instances were all taken
  // (dds::Reader::renewals): a flood of names a live participant holds.
  std::int64_t readerRenewals() const;
  // Robots the state reader has heard since it was made or renewed
  // (dds::Reader::instances).
  // (kRos2: the robots heard.)
  std::size_t stateInstances() const;
  // Commands whose status is kept (all robots), and sense requests whose
  // result is kept: each at most the bound above.
  std::size_t keptCommands() const;
  std::size_t keptSenseRequests() const;
  // Driver stamp -> world model updated, per state sample (ns, system clock;
  // the most recent 10000).
  std::vector<std::int64_t> stateLatencies() const;

 private:
  struct Robot {
    RobotInfo info;
    execution::Clock::time_point arrived;
  };
  struct Object {
    ObjectInfo info;
    execution::Clock::time_point seen;
  };
  struct Sent {
    std::string command_id;
    std::optional<execution::CommandStatus> status;  // the latest reported, if any
  };
  struct SenseSent {
    std::string request_id;
    std::optional<execution::SensedValue> result;  // the first answer
  };
  void rememberCommand(const std::string& robot, const std::string& command_id);
  // A robot's state and a command's status, from either profile.
  void onState(const dds::JointState& s);
  void onStatus(const dds::CommandStatus& s);
  // The ROS 2 robot `robot`, or null (kRos2).
  std::shared_ptr<ros2::RobotClient> ros2Robot(const std::string& robot) const;
  // Counts a dropped sample (with mutex_ held); the warning to log, if one
  // is due.
  std::optional<std::string> dropped(const std::string& what);
  // With mutex_ held, on a full table: erases its stalest entry if that has
  // been silent for longer than `silent` (and `may_forget` allows it); true
  // when there is room now.
  template <typename Table, typename Stamp, typename MayForget>
  bool makeRoom(Table& table, std::size_t bound, Stamp stamp, double silent, MayForget may_forget);

  double live_timeout_;
  double forget_objects_after_;
  mutable std::mutex mutex_;
  std::map<std::string, Robot> robots_;
  std::map<std::string, std::deque<Sent>> commands_;  // robot -> commands sent, oldest first
  std::map<std::string, Object> objects_;
  std::deque<SenseSent> sense_requests_;  // oldest first
  std::vector<std::int64_t> latencies_;
  std::size_t latency_next_ = 0;
  std::atomic<std::int64_t> invalid_{0};
  std::atomic<std::int64_t> dropped_{0};
  std::atomic<std::int64_t> forgotten_{0};
  std::int64_t dropped_unlogged_ = 0;
  std::optional<execution::Clock::time_point> drop_logged_;
  std::function<void(const ObjectInfo&, bool)> detection_handler_;

  DdsProfile profile_;
  dds::Participant participant_;
  std::unique_ptr<dds::Writer<dds::JointTrajectory>> trajectory_;  // kKvp
  std::unique_ptr<dds::Writer<dds::GripperCommand>> gripper_;      // kKvp
  dds::Writer<dds::SenseRequest> sense_request_;
  mutable std::mutex ros2_mutex_;  // guards ros2_robots_ (kRos2)
  std::map<std::string, std::shared_ptr<ros2::RobotClient>> ros2_robots_;
  std::unique_ptr<dds::Reader<dds::JointState>> state_reader_;      // kKvp
  std::unique_ptr<dds::Reader<dds::CommandStatus>> status_reader_;  // kKvp
  std::unique_ptr<dds::Reader<dds::Detections>> detections_reader_;
  std::unique_ptr<dds::Reader<dds::SenseResult>> result_reader_;
};

}  // namespace kvp::server
