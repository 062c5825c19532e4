#include "driver/driver.h"

#include <algorithm>
#include <iostream>

#include "core/error.h"
#include "dds/dds.h"
#include "dds/validate.h"

namespace kvp::driver {

struct Driver::Impl {
  DriverOptions options;
  DriverCallbacks callbacks;
  dds::Participant participant;
  dds::Writer<dds::JointState> state;
  dds::Writer<dds::CommandStatus> status;
  dds::Writer<dds::Detections> detections;
  std::unique_ptr<dds::Writer<dds::SenseResult>> sense_result;
  std::unique_ptr<dds::Reader<dds::JointTrajectory>> trajectory;
  std::unique_ptr<dds::Reader<dds::GripperCommand>> gripper;
  std::unique_ptr<dds::Reader<dds::SenseRequest>> sense_request;

  Impl(const DriverOptions& o, DriverCallbacks c)
      : options(o),
        callbacks(std::move(c)),
        participant(o.domain_id, o.name),
        state(participant),
        status(participant),
        detections(participant) {
    if (!callbacks.on_invalid)
      callbacks.on_invalid = [name = o.name](const std::string& m) { std::cerr << name << ": ignored " << m << "\n"; };
  }

  bool controls(const std::string& robot) const {
    return options.robots.empty() ||
           std::find(options.robots.begin(), options.robots.end(), robot) != options.robots.end();
  }

  void reject(const std::string& robot, const std::string& command_id, const std::string& message) {
    callbacks.on_invalid(message);
    if (robot.empty() || command_id.empty()) return;  // nobody to answer
    dds::CommandStatus s{robot, command_id, dds::CommandState::kRejected, 0.0, message, dds::nowNs()};
    status.write(s);
  }
};

Driver::Driver(const DriverOptions& options, DriverCallbacks callbacks)
    : impl_(std::make_unique<Impl>(options, std::move(callbacks))) {
  Impl* impl = impl_.get();
  if (impl->callbacks.on_trajectory) {
    impl->trajectory =
        std::make_unique<dds::Reader<dds::JointTrajectory>>(impl->participant, [impl](const dds::JointTrajectory& t) {
          if (!impl->controls(t.robot)) return;
          try {
            dds::validate(t);
          } catch (const ValidationError& e) {
            impl->reject(t.robot, t.command_id, e.message());
            return;
          }
          impl->callbacks.on_trajectory(t);
        });
  }
  if (impl->callbacks.on_gripper) {
    impl->gripper =
        std::make_unique<dds::Reader<dds::GripperCommand>>(impl->participant, [impl](const dds::GripperCommand& g) {
          if (!impl->controls(g.robot)) return;
          try {
            dds::validate(g);
          } catch (const ValidationError& e) {
            impl->reject(g.robot, g.command_id, e.message());
            return;
          }
          impl->callbacks.on_gripper(g);
        });
  }
  if (impl->callbacks.on_sense_request) {
    impl->sense_result = std::make_unique<dds::Writer<dds::SenseResult>>(impl->participant);
    impl->sense_request =
        std::make_unique<dds::Reader<dds::SenseRequest>>(impl->participant, [impl](const dds::SenseRequest& r) {
          try {
            dds::validate(r);
          } catch (const ValidationError& e) {
            impl->callbacks.on_invalid(e.message());
            return;
          }
          std::optional<dds::SenseResult> answer = impl->callbacks.on_sense_request(r);
          if (!answer) return;
          answer->request_id = r.request_id;
          if (answer->fluent.empty()) answer->fluent = r.fluent;
          try {
            dds::validate(*answer);
          } catch (const ValidationError& e) {
            impl->callbacks.on_invalid("own answer: " + e.message());
            return;
          }
          impl->sense_result->write(*answer);
        });
  }
}

Driver::~Driver() = default;

void Driver::publishState(dds::JointState state) {
  dds::validate(state);
  if (state.stamp_ns == 0) state.stamp_ns = dds::nowNs();
  impl_->state.write(state);
}

void Driver::publishStatus(dds::CommandStatus status) {
  dds::validate(status);
  if (status.stamp_ns == 0) status.stamp_ns = dds::nowNs();
  impl_->status.write(status);
}

void Driver::publishDetections(dds::Detections detections) {
  dds::validate(detections);
  if (detections.stamp_ns == 0) detections.stamp_ns = dds::nowNs();
  impl_->detections.write(detections);
}

void Driver::reportStatus(const std::string& robot, const std::string& command_id, dds::CommandState state,
                          double progress, const std::string& message) {
  publishStatus({robot, command_id, state, progress, message, 0});
}

bool Driver::waitForStateSubscribers(int count, std::chrono::milliseconds timeout) const {
  return impl_->state.waitForMatch(count, timeout);
}

bool Driver::waitForTrajectoryPublishers(int count, std::chrono::milliseconds timeout) const {
  return impl_->trajectory && impl_->trajectory->waitForMatch(count, timeout);
}

bool Driver::controls(const std::string& robot) const { return impl_->controls(robot); }

}  // namespace kvp::driver
