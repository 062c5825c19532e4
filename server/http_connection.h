#pragma once
// How kvp-server holds its HTTP connections, so that slow or hostile clients
// cannot starve the others (server-internal; only http.cpp includes this):
//
// - ElasticThreadPool: httplib serves one connection per thread. The pool
//   keeps `warm` threads and grows, one thread per waiting connection, up to
//   `max`; threads idle past a while end again. Two hundred silent
//   connections get two hundred threads, and a health probe still gets one.
// - GuardedServer: each request must arrive whole (request line, headers,
//   body) within a deadline, and may not be longer than a byte budget; a
//   client that sends one byte every few seconds is cut off at the deadline,
//   and an endless chunked body at the budget. The same holds over TLS
//   (TlsContext): the handshake must end within the deadline too, and a
//   client that stops in the middle of a TLS record cannot hold a read.
// - closeAfterResponse(): a handler that answered without reading the body
//   (413, 401) asks for the connection to be closed after its answer.

#include <httplib.h>
#include <openssl/ssl.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace kvp::server {

class ElasticThreadPool : public httplib::TaskQueue {
 public:
  ElasticThreadPool(std::size_t warm, std::size_t max, std::chrono::milliseconds idle_end);
  ~ElasticThreadPool() override;
  ElasticThreadPool(const ElasticThreadPool&) = delete;
  ElasticThreadPool& operator=(const ElasticThreadPool&) = delete;

  void enqueue(std::function<void()> fn) override;
  void shutdown() override;

  // Threads now, and the most there have been.
  std::size_t threads() const;
  std::size_t peakThreads() const;

 private:
  void spawnLocked();
  void work(std::size_t id);
  void joinEndedLocked();

  const std::size_t warm_, max_;
  const std::chrono::milliseconds idle_end_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::function<void()>> jobs_;
  std::map<std::size_t, std::thread> threads_;
  std::vector<std::size_t> ended_;
  std::size_t next_id_ = 0, idle_ = 0, peak_ = 0;
  bool shutdown_ = false;
};

struct ConnectionLimits {
  std::chrono::milliseconds request_deadline{30000};  // the whole request must arrive within this
  std::size_t request_bytes = std::size_t{9} << 20;   // request line + headers + body, at most
};

// A server certificate (chain) and its private key, for TLS 1.2 and later.
class TlsContext {
 public:
  // PEM files. @throws kvp::IoError naming the file and OpenSSL's reason.
  TlsContext(const std::string& cert_file, const std::string& key_file);
  ~TlsContext();
  TlsContext(const TlsContext&) = delete;
  TlsContext& operator=(const TlsContext&) = delete;

  SSL_CTX* get() const { return ctx_; }

 private:
  SSL_CTX* ctx_ = nullptr;
};

class GuardedServer : public httplib::Server {
 public:
  // `tls`: serve HTTPS with it; nullptr: plain HTTP.
  explicit GuardedServer(ConnectionLimits limits, std::unique_ptr<TlsContext> tls = nullptr)
      : limits_(limits), tls_(std::move(tls)) {}

  // Stops accepting. A connection between requests ends at once (within
  // 100 ms); one within a request has up to `grace` more to read it and
  // write its answer (the drain), then its waits end.
  void stopWithin(std::chrono::milliseconds grace);

 private:
  bool process_and_close_socket(socket_t sock) override;

  ConnectionLimits limits_;
  std::unique_ptr<TlsContext> tls_;
  // steady_clock ticks: until stopWithin, never.
  std::atomic<std::chrono::steady_clock::rep> hard_stop_{
      std::chrono::steady_clock::time_point::max().time_since_epoch().count()};
};

// From a handler: close this connection once the answer is written.
void closeAfterResponse();

}  // namespace kvp::server
