#include "server/http_connection.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace kvp::server {

// --- ElasticThreadPool --------------------------------------------------------

ElasticThreadPool::ElasticThreadPool(std::size_t warm, std::size_t max, std::chrono::milliseconds idle_end)
    : warm_(std::max<std::size_t>(1, warm)), max_(std::max(max, std::max<std::size_t>(1, warm))), idle_end_(idle_end) {
  std::lock_guard lock(mutex_);
  for (std::size_t i = 0; i < warm_; ++i) spawnLocked();
}

ElasticThreadPool::~ElasticThreadPool() { shutdown(); }

void ElasticThreadPool::spawnLocked() {
  std::size_t id = next_id_++;
  threads_.emplace(id, std::thread(&ElasticThreadPool::work, this, id));
  peak_ = std::max(peak_, threads_.size() - ended_.size());
}

void ElasticThreadPool::joinEndedLocked() {
  // An ended thread has left work() but for its return: joining under the
  // lock cannot deadlock.
  for (std::size_t id : ended_) {
    auto it = threads_.find(id);
    if (it == threads_.end()) continue;
    it->second.join();
    threads_.erase(it);
  }
  ended_.clear();
}

void ElasticThreadPool::enqueue(std::function<void()> fn) {
  std::lock_guard lock(mutex_);
  joinEndedLocked();
  jobs_.push_back(std::move(fn));
  if (jobs_.size() > idle_ && threads_.size() < max_ && !shutdown_) spawnLocked();
  ready_.notify_one();
}

void ElasticThreadPool::work(std::size_t id) {
  std::unique_lock lock(mutex_);
  for (;;) {
    ++idle_;
    bool woken = ready_.wait_for(lock, idle_end_, [this] { return shutdown_ || !jobs_.empty(); });
    --idle_;
    if (!jobs_.empty()) {
      std::function<void()> job = std::move(jobs_.front());
      jobs_.pop_front();
      lock.unlock();
      job();
      lock.lock();
      continue;
    }
    if (shutdown_) break;
    std::size_t live = threads_.size() - ended_.size();
    if (!woken && live > warm_) break;  // idle for a while, and more threads than the warm ones
  }
  ended_.push_back(id);
}

void ElasticThreadPool::shutdown() {
  std::map<std::size_t, std::thread> threads;
  {
    std::lock_guard lock(mutex_);
    shutdown_ = true;
    ready_.notify_all();
    threads.swap(threads_);
    ended_.clear();
  }
  // The workers finish the queued connections first.
  for (auto& [id, t] : threads) {
    if (t.joinable()) t.join();
  }
}

std::size_t ElasticThreadPool::threads() const {
  std::lock_guard lock(mutex_);
  return threads_.size() - ended_.size();
}

std::size_t ElasticThreadPool::peakThreads() const {
  std::lock_guard lock(mutex_);
  return peak_;
}

// --- the connection -----------------------------------------------------------

namespace {

thread_local bool t_close_after_response = false;

using Clock = std::chrono::steady_clock;

// Waits for `events` on `fd` for at most `ms` (0: just look); true when ready.
bool waitFor(int fd, short events, std::chrono::milliseconds ms) {
  pollfd p{fd, events, 0};
  auto end = Clock::now() + ms;
  for (;;) {
    auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count();
    int r = ::poll(&p, 1, static_cast<int>(std::clamp<long long>(left, 0, 1 << 30)));
    if (r > 0) return true;
    if (r == 0) return false;
    if (errno != EINTR) return false;
  }
}

void addressOf(int fd, bool peer, std::string& ip, int& port) {
  sockaddr_storage addr{};
  socklen_t len = sizeof(addr);
  int r = peer ? ::getpeername(fd, reinterpret_cast<sockaddr*>(&addr), &len)
               : ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  ip.clear();
  port = 0;
  if (r != 0) return;
  char text[INET6_ADDRSTRLEN] = {};
  if (addr.ss_family == AF_INET) {
    auto* a = reinterpret_cast<sockaddr_in*>(&addr);
    ::inet_ntop(AF_INET, &a->sin_addr, text, sizeof(text));
    port = ntohs(a->sin_port);
  } else if (addr.ss_family == AF_INET6) {
    auto* a = reinterpret_cast<sockaddr_in6*>(&addr);
    ::inet_ntop(AF_INET6, &a->sin6_addr, text, sizeof(text));
    port = ntohs(a->sin6_port);
  }
  ip = text;
}

// A socket stream whose reads stop at the request's deadline and budget.
// httplib reads the request line and headers one byte at a time: reads are
// buffered.
class DeadlineStream final : public httplib::Stream {
 public:
  DeadlineStream(int fd, std::chrono::milliseconds write_timeout) : fd_(fd), write_timeout_(write_timeout) {}

  void startRequest(const ConnectionLimits& limits) {
    deadline_ = Clock::now() + limits.request_deadline;
    budget_ = limits.request_bytes;
  }
  // A read of the last request ran into its deadline or budget (httplib may
  // still have answered it, with a 400): the connection is done.
  bool cutShort() const { return cut_short_; }

  // Waits up to `wait` for the first byte of a request; gives up early when
  // `running()` turns false (the server stops).
  template <class Running>
  bool waitForRequest(std::chrono::milliseconds wait, Running running) {
    if (pos_ < len_) return true;
    auto end = Clock::now() + wait;
    while (running()) {
      auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
      if (left.count() <= 0) return false;
      if (waitFor(fd_, POLLIN, std::min(left, std::chrono::milliseconds(100)))) return true;
    }
    return false;
  }

  bool is_readable() const override { return pos_ < len_ || waitFor(fd_, POLLIN, left()); }
  bool is_writable() const override { return waitFor(fd_, POLLOUT, write_timeout_); }

  ssize_t read(char* ptr, size_t size) override {
    if (pos_ < len_) {
      std::size_t n = std::min(size, len_ - pos_);
      std::memcpy(ptr, buffer_ + pos_, n);
      pos_ += n;
      return static_cast<ssize_t>(n);
    }
    if (budget_ == 0 || !waitFor(fd_, POLLIN, left())) {
      cut_short_ = true;
      return -1;
    }
    bool direct = size >= sizeof(buffer_);
    std::size_t want = std::min(direct ? size : sizeof(buffer_), budget_);
    ssize_t n;
    do {
      n = ::recv(fd_, direct ? ptr : buffer_, want, 0);
    } while (n < 0 && errno == EINTR);
    if (n <= 0) return n;
    budget_ -= static_cast<std::size_t>(n);
    if (direct) return n;
    pos_ = 0;
    len_ = static_cast<std::size_t>(n);
    return read(ptr, size);
  }

  ssize_t write(const char* ptr, size_t size) override {
    if (!is_writable()) return -1;
    ssize_t n;
    do {
      n = ::send(fd_, ptr, size, MSG_NOSIGNAL);
    } while (n < 0 && errno == EINTR);
    return n;
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override { addressOf(fd_, true, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { addressOf(fd_, false, ip, port); }
  socket_t socket() const override { return fd_; }

 private:
  std::chrono::milliseconds left() const {
    return std::max(std::chrono::milliseconds(0),
                    std::chrono::duration_cast<std::chrono::milliseconds>(deadline_ - Clock::now()));
  }

  int fd_;
  std::chrono::milliseconds write_timeout_;
  Clock::time_point deadline_ = Clock::now();
  std::size_t budget_ = 0;
  bool cut_short_ = false;
  char buffer_[4096];
  std::size_t pos_ = 0, len_ = 0;
};

}  // namespace

void closeAfterResponse() { t_close_after_response = true; }

bool GuardedServer::process_and_close_socket(socket_t sock) {
  DeadlineStream stream(
      sock, std::chrono::seconds(write_timeout_sec_) +
                std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::microseconds(write_timeout_usec_)));
  auto running = [this] { return svr_sock_ != INVALID_SOCKET; };
  bool ok = false;
  for (std::size_t left = keep_alive_max_count_; left > 0; --left) {
    if (!stream.waitForRequest(std::chrono::seconds(keep_alive_timeout_sec_), running)) break;
    stream.startRequest(limits_);
    bool close_connection = left == 1 || !running();
    bool connection_closed = false;
    t_close_after_response = false;
    ok = process_request(stream, close_connection, connection_closed, nullptr);
    if (!ok || connection_closed || close_connection || t_close_after_response || stream.cutShort()) break;
  }
  t_close_after_response = false;
  ::shutdown(sock, SHUT_RDWR);
  ::close(sock);
  return ok;
}

}  // namespace kvp::server
