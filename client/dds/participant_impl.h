#pragma once
// The Fast DDS side of a kvp::dds::Participant, for the code that adds its
// own topics on it (kvp_dds itself, the ROS 2 profile in client/ros2). Not
// installed, not for drivers: it exposes Fast DDS.

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <map>
#include <mutex>
#include <string>

#include "dds/dds.h"

namespace kvp::dds {

struct Participant::Impl {
  eprosima::fastdds::dds::DomainParticipant* participant = nullptr;
  eprosima::fastdds::dds::Publisher* publisher = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber = nullptr;
  std::mutex mutex;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics;

  // Topic `name` of the type `support` describes (taken over: deleted when
  // the type is registered already), made once per name and kept with the
  // participant. Several topics may share one type.
  // @throws DdsError if Fast DDS refuses the type or the topic.
  eprosima::fastdds::dds::Topic* topic(const std::string& name, eprosima::fastdds::dds::TopicDataType* support);
};

}  // namespace kvp::dds
