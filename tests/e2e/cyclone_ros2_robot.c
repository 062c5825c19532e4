/* A ROS 2 robot as a ROS 2 driver without an action server shows itself on
 * DDS, written against Cyclone DDS (C, types from cyclone_ros2.idl by
 * Cyclone's idlc), for the ros2 profile's interoperability test: it
 * publishes sensor_msgs/JointState on rt/NAMESPACE/joint_states at 50 Hz
 * (BEST_EFFORT, ROS 2's sensor-data QoS), subscribes to trajectory_msgs/
 * JointTrajectory on rt/NAMESPACE/joint_trajectory_controller/joint_trajectory
 * (RELIABLE), prints each trajectory it gets (its joints and its last point)
 * and follows it in real time, straight lines between points. With --stuck
 * it prints but does not move.
 *
 * usage: kvp-cyclone-ros2-robot [--stuck] DOMAIN NAMESPACE SECONDS JOINT=VALUE...
 * exit: 0 after SECONDS, 2 on bad arguments, 1 when DDS fails. */

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cyclone_ros2.h"
#include "dds/dds.h"

#define MAX_JOINTS 32
#define MAX_POINTS 4096

static uint64_t nowNs(void) {
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

/* The trajectory being followed: per point its time and, per robot joint,
 * the position (the current one for joints the trajectory does not name). */
static double g_times[MAX_POINTS];
static double g_points[MAX_POINTS][MAX_JOINTS];
static unsigned g_count = 0;
static uint64_t g_started = 0;

int main(int argc, char** argv) {
  int stuck = 0;
  int first = 1;
  if (argc > 1 && strcmp(argv[1], "--stuck") == 0) stuck = 1, first = 2;
  if (argc - first < 4 || argc - first - 3 > MAX_JOINTS) {
    fprintf(stderr, "usage: kvp-cyclone-ros2-robot [--stuck] DOMAIN NAMESPACE SECONDS JOINT=VALUE... (1..%d joints)\n",
            MAX_JOINTS);
    return 2;
  }
  char* end = NULL;
  const long domain = strtol(argv[first], &end, 10);
  if (*end != '\0' || domain < 0 || domain > 232) {
    fprintf(stderr, "kvp-cyclone-ros2-robot: DOMAIN '%s' is not an integer in [0, 232]\n", argv[first]);
    return 2;
  }
  const char* ns = argv[first + 1];
  const double seconds = strtod(argv[first + 2], &end);
  if (*end != '\0' || !(seconds > 0.0)) {
    fprintf(stderr, "kvp-cyclone-ros2-robot: SECONDS '%s' is not a positive number\n", argv[first + 2]);
    return 2;
  }
  const unsigned joints = (unsigned)(argc - first - 3);
  char* names[MAX_JOINTS];
  double q[MAX_JOINTS], v[MAX_JOINTS];
  for (unsigned j = 0; j < joints; ++j) {
    char* arg = argv[first + 3 + (int)j];
    char* eq = strchr(arg, '=');
    if (!eq || eq == arg) {
      fprintf(stderr, "kvp-cyclone-ros2-robot: '%s' is not JOINT=VALUE\n", arg);
      return 2;
    }
    *eq = '\0';
    names[j] = arg;
    q[j] = strtod(eq + 1, &end);
    if (*end != '\0') {
      fprintf(stderr, "kvp-cyclone-ros2-robot: '%s' of joint %s is not a number\n", eq + 1, arg);
      return 2;
    }
    v[j] = 0.0;
  }

  char state_name[256], trajectory_name[256];
  snprintf(state_name, sizeof state_name, "rt%s/joint_states", ns);
  snprintf(trajectory_name, sizeof trajectory_name, "rt%s/joint_trajectory_controller/joint_trajectory", ns);
  const dds_entity_t participant = dds_create_participant((dds_domainid_t)domain, NULL, NULL);
  if (participant < 0) {
    fprintf(stderr, "kvp-cyclone-ros2-robot: dds_create_participant: %s\n", dds_strretcode(-participant));
    return 1;
  }
  const dds_entity_t state_topic =
      dds_create_topic(participant, &sensor_msgs_msg_dds__JointState__desc, state_name, NULL, NULL);
  const dds_entity_t trajectory_topic =
      dds_create_topic(participant, &trajectory_msgs_msg_dds__JointTrajectory__desc, trajectory_name, NULL, NULL);
  if (state_topic < 0 || trajectory_topic < 0) {
    fprintf(stderr, "kvp-cyclone-ros2-robot: dds_create_topic failed\n");
    return 1;
  }
  dds_qos_t* sensor = dds_create_qos();
  dds_qset_reliability(sensor, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(sensor, DDS_HISTORY_KEEP_LAST, 5);
  dds_qos_t* command = dds_create_qos();
  dds_qset_reliability(command, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(command, DDS_HISTORY_KEEP_LAST, 10);
  const dds_entity_t writer = dds_create_writer(participant, state_topic, sensor, NULL);
  const dds_entity_t reader = dds_create_reader(participant, trajectory_topic, command, NULL);
  dds_delete_qos(sensor);
  dds_delete_qos(command);
  if (writer < 0 || reader < 0) {
    fprintf(stderr, "kvp-cyclone-ros2-robot: cannot create the writer or reader\n");
    return 1;
  }
  printf("kvp-cyclone-ros2-robot: ready on DDS domain %ld, %s and %s, %u joints%s\n", domain, state_name,
         trajectory_name, joints, stuck ? ", stuck" : "");
  fflush(stdout);

  sensor_msgs_msg_dds__JointState_ state;
  memset(&state, 0, sizeof state);
  state.header.frame_id = "";
  state.name._buffer = names;
  state.name._length = state.name._maximum = joints;
  state.position._buffer = q;
  state.position._length = state.position._maximum = joints;
  state.velocity._buffer = v;
  state.velocity._length = state.velocity._maximum = joints;

  void* samples[1];
  samples[0] = trajectory_msgs_msg_dds__JointTrajectory___alloc();
  dds_sample_info_t infos[1];
  const uint64_t until = nowNs() + (uint64_t)(seconds * 1e9);
  while (nowNs() < until) {
    while (dds_take(reader, samples, infos, 1, 1) > 0) {
      if (!infos[0].valid_data) continue;
      const trajectory_msgs_msg_dds__JointTrajectory_* t = (const trajectory_msgs_msg_dds__JointTrajectory_*)samples[0];
      printf("trajectory %u points, joints", (unsigned)t->points._length);
      for (uint32_t k = 0; k < t->joint_names._length; ++k) printf(" %s", t->joint_names._buffer[k]);
      if (t->points._length > 0) {
        const trajectory_msgs_msg_dds__JointTrajectoryPoint_* last = &t->points._buffer[t->points._length - 1];
        printf(", end");
        for (uint32_t k = 0; k < last->positions._length; ++k) printf(" %.9g", last->positions._buffer[k]);
        printf(" at %.6f s", (double)last->time_from_start.sec + (double)last->time_from_start.nanosec * 1e-9);
      }
      printf("\n");
      fflush(stdout);
      /* Follow it (an empty one: hold where it is). */
      g_count = 0;
      if (stuck || t->points._length > MAX_POINTS) continue;
      for (uint32_t p = 0; p < t->points._length; ++p) {
        const trajectory_msgs_msg_dds__JointTrajectoryPoint_* pt = &t->points._buffer[p];
        g_times[p] = (double)pt->time_from_start.sec + (double)pt->time_from_start.nanosec * 1e-9;
        for (unsigned j = 0; j < joints; ++j) {
          g_points[p][j] = q[j];
          for (uint32_t k = 0; k < t->joint_names._length && k < pt->positions._length; ++k)
            if (strcmp(t->joint_names._buffer[k], names[j]) == 0) g_points[p][j] = pt->positions._buffer[k];
        }
      }
      g_count = t->points._length;
      g_started = nowNs();
    }
    if (g_count > 0) {
      const double time = (double)(nowNs() - g_started) * 1e-9;
      unsigned p = 0;
      while (p + 1 < g_count && g_times[p + 1] < time) ++p;
      for (unsigned j = 0; j < joints; ++j) {
        if (time >= g_times[g_count - 1] || p + 1 >= g_count) {
          q[j] = g_points[g_count - 1][j];
        } else {
          const double h = g_times[p + 1] - g_times[p];
          const double s = h > 0 ? (time - g_times[p]) / h : 1.0;
          q[j] = g_points[p][j] + (s < 0 ? 0 : s) * (g_points[p + 1][j] - g_points[p][j]);
        }
      }
      if (time >= g_times[g_count - 1]) g_count = 0;
    }
    const uint64_t now = nowNs();
    state.header.stamp.sec = (int32_t)(now / 1000000000u);
    state.header.stamp.nanosec = (uint32_t)(now % 1000000000u);
    if (dds_write(writer, &state) < 0) {
      fprintf(stderr, "kvp-cyclone-ros2-robot: dds_write failed\n");
      return 1;
    }
    dds_sleepfor(DDS_MSECS(20));
  }
  trajectory_msgs_msg_dds__JointTrajectory__free(samples[0], DDS_FREE_ALL);
  dds_delete(participant);
  return 0;
}
