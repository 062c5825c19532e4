#include "server/http_connection.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <openssl/err.h>
#include <openssl/x509.h>
#include <poll.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string>

#include "core/error.h"
#include "core/log.h"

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

// How long a connection reads and drops what a client still sends after an
// answer given before its request was read whole (DeadlineStream::linger).
constexpr std::chrono::milliseconds kLinger{2000};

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

// What OpenSSL last said on this thread, and the queue cleared.
std::string tlsError() {
  std::string out;
  while (unsigned long e = ERR_get_error()) {
    char text[256];
    ERR_error_string_n(e, text, sizeof text);
    out += (out.empty() ? "" : "; ") + std::string(text);
  }
  return out.empty() ? "unknown reason" : out;
}

// A socket stream whose reads stop at the request's deadline and budget,
// plain or over TLS. httplib reads the request line and headers one byte at
// a time: reads are buffered. Over TLS the socket is non-blocking, so that a
// record that never ends cannot hold a read past the deadline.
class DeadlineStream final : public httplib::Stream {
 public:
  // `listening()` turns false when the server stops accepting: waits
  // between requests end then (within 100 ms). `hard_stop()`: when waits
  // within a request end, whatever their deadline (the drain's end).
  DeadlineStream(int fd, std::chrono::milliseconds write_timeout, std::function<bool()> listening,
                 std::function<Clock::time_point()> hard_stop)
      : fd_(fd), write_timeout_(write_timeout), listening_(std::move(listening)), hard_stop_(std::move(hard_stop)) {}
  ~DeadlineStream() override { endTls(); }
  DeadlineStream(const DeadlineStream&) = delete;
  DeadlineStream& operator=(const DeadlineStream&) = delete;

  // TLS with `tls` from here on: the handshake, which must end within
  // `deadline`; false (logged at debug) if it does not.
  bool startTls(const TlsContext& tls, std::chrono::milliseconds deadline) {
    const int flags = ::fcntl(fd_, F_GETFL);
    if (flags < 0 || ::fcntl(fd_, F_SETFL, flags | O_NONBLOCK) != 0) return false;
    ERR_clear_error();
    ssl_ = SSL_new(tls.get());
    if (!ssl_ || SSL_set_fd(ssl_, fd_) != 1) return false;
    deadline_ = Clock::now() + deadline;
    for (;;) {
      ERR_clear_error();
      const int r = SSL_accept(ssl_);
      if (r == 1) return handshaken_ = true;
      const short events = wanted(SSL_get_error(ssl_, r));
      if (events == 0) {
        log()->debug("TLS handshake failed: {}", tlsError());
        return false;
      }
      if (!waitSliced(events, left(), false)) return false;
    }
  }

  // After an answer given before its request was read whole (413, 401, a
  // request cut short): ends our side (FIN after the answer) and reads and
  // drops what the client still sends, until it stops or for `most`.
  // Closing with unread bytes would send a reset, which can make the
  // client's system drop the answer before the client reads it.
  void linger(std::chrono::milliseconds most) {
    ::shutdown(fd_, SHUT_WR);
    const auto end = Clock::now() + most;
    char sink[16384];
    for (;;) {
      auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
      if (left.count() <= 0 || !waitSliced(POLLIN, left, false)) return;
      ssize_t n;
      do {
        n = ::recv(fd_, sink, sizeof sink, 0);
      } while (n < 0 && errno == EINTR);
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK)) return;
    }
  }

  // Ends TLS (one close_notify, not waiting for the answer); before the
  // socket closes, since its number may be reused at once.
  void endTls() {
    if (!ssl_) return;
    ERR_clear_error();
    if (handshaken_ && !tls_failed_) SSL_shutdown(ssl_);  // not after a fatal error (OpenSSL's rule)
    SSL_free(ssl_);
    ssl_ = nullptr;
    ERR_clear_error();
  }

  void startRequest(const ConnectionLimits& limits) {
    deadline_ = Clock::now() + limits.request_deadline;
    budget_ = limits.request_bytes;
  }
  // A read of the last request ran into its deadline or budget (httplib may
  // still have answered it, with a 400): the connection is done.
  bool cutShort() const { return cut_short_; }

  // Waits up to `wait` for the first byte of a request.
  bool waitForRequest(std::chrono::milliseconds wait) { return buffered() || waitSliced(POLLIN, wait, false); }

  bool is_readable() const override { return buffered() || waitSliced(POLLIN, left(), true); }
  bool is_writable() const override { return waitSliced(POLLOUT, write_timeout_, true); }

  ssize_t read(char* ptr, size_t size) override {
    if (pos_ < len_) {
      std::size_t n = std::min(size, len_ - pos_);
      std::memcpy(ptr, buffer_ + pos_, n);
      pos_ += n;
      return static_cast<ssize_t>(n);
    }
    if (budget_ == 0) {
      cut_short_ = true;
      return -1;
    }
    bool direct = size >= sizeof(buffer_);
    std::size_t want = std::min(direct ? size : sizeof(buffer_), budget_);
    ssize_t n = receive(direct ? ptr : buffer_, want);
    if (n <= 0) return n;
    budget_ -= static_cast<std::size_t>(n);
    if (direct) return n;
    pos_ = 0;
    len_ = static_cast<std::size_t>(n);
    return read(ptr, size);
  }

  // A write that fails (or times out) fails every later one at once:
  // httplib writes an answer's body even when its headers could not go out.
  ssize_t write(const char* ptr, size_t size) override {
    if (write_failed_) return -1;
    if (size == 0) return 0;
    const ssize_t n = ssl_ ? sendTls(ptr, size) : sendPlain(ptr, size);
    write_failed_ = n <= 0;
    return n;
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override { addressOf(fd_, true, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { addressOf(fd_, false, ip, port); }
  socket_t socket() const override { return fd_; }

 private:
  // Waits up to `wait` for `events`, in slices: between requests
  // (`in_request` false) while the server listens, within one until the
  // hard stop.
  bool waitSliced(short events, std::chrono::milliseconds wait, bool in_request) const {
    const auto end = Clock::now() + wait;
    while (in_request ? Clock::now() < hard_stop_() : listening_()) {
      auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
      if (left.count() <= 0) return false;
      if (waitFor(fd_, events, std::min(left, std::chrono::milliseconds(100)))) return true;
    }
    return false;
  }

  // The poll events OpenSSL's `error` waits for; 0 for a real error.
  static short wanted(int error) {
    return error == SSL_ERROR_WANT_READ ? POLLIN : error == SSL_ERROR_WANT_WRITE ? POLLOUT : 0;
  }

  // Bytes read and not handed out yet, here or inside OpenSSL.
  bool buffered() const { return pos_ < len_ || (ssl_ && SSL_has_pending(ssl_)); }

  // Up to `want` bytes into `into` before the deadline: > 0 bytes, 0 at the
  // end of the stream, -1 (cut_short_ at the deadline) otherwise.
  ssize_t receive(char* into, std::size_t want) {
    short events = POLLIN;
    for (;;) {
      if (!(ssl_ && SSL_has_pending(ssl_)) && !waitSliced(events, left(), true)) {
        cut_short_ = true;
        return -1;
      }
      if (!ssl_) {
        ssize_t n;
        do {
          n = ::recv(fd_, into, want, 0);
        } while (n < 0 && errno == EINTR);
        return n;
      }
      ERR_clear_error();
      const int n = SSL_read(ssl_, into, static_cast<int>(std::min<std::size_t>(want, 1 << 30)));
      if (n > 0) return n;
      const int error = SSL_get_error(ssl_, n);
      if (error == SSL_ERROR_ZERO_RETURN) return 0;
      events = wanted(error);
      if (events == 0) {
        tls_failed_ = true;
        return -1;
      }
    }
  }

  // Some of `size` bytes, without blocking past the write timeout or the
  // hard stop (a blocking send would wait for room for all of them).
  ssize_t sendPlain(const char* ptr, size_t size) {
    const auto end = Clock::now() + write_timeout_;
    for (;;) {
      auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
      if (left.count() <= 0 || !waitSliced(POLLOUT, left, true)) return -1;
      const ssize_t n = ::send(fd_, ptr, size, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n >= 0 || (errno != EINTR && errno != EAGAIN && errno != EWOULDBLOCK)) return n;
    }
  }

  ssize_t sendTls(const char* ptr, size_t size) {
    const int chunk = static_cast<int>(std::min<std::size_t>(size, 1 << 30));
    const auto end = Clock::now() + write_timeout_;
    for (;;) {
      ERR_clear_error();
      const int n = SSL_write(ssl_, ptr, chunk);
      if (n > 0) return n;
      const short events = wanted(SSL_get_error(ssl_, n));
      tls_failed_ = tls_failed_ || events == 0;
      auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
      if (events == 0 || left.count() <= 0 || !waitSliced(events, left, true)) return -1;
    }
  }

  std::chrono::milliseconds left() const {
    return std::max(std::chrono::milliseconds(0),
                    std::chrono::duration_cast<std::chrono::milliseconds>(deadline_ - Clock::now()));
  }

  int fd_;
  std::chrono::milliseconds write_timeout_;
  std::function<bool()> listening_;
  std::function<Clock::time_point()> hard_stop_;
  SSL* ssl_ = nullptr;  // nullptr: plain
  bool handshaken_ = false;
  bool tls_failed_ = false;  // a fatal TLS error: no close_notify
  bool write_failed_ = false;
  Clock::time_point deadline_ = Clock::now();
  std::size_t budget_ = 0;
  bool cut_short_ = false;
  char buffer_[4096];
  std::size_t pos_ = 0, len_ = 0;
};

}  // namespace

void closeAfterResponse() { t_close_after_response = true; }

// TLS 1.2 suites with forward secrecy and authenticated encryption only
// (TLS 1.3's are all of that kind and stay OpenSSL's).
constexpr const char* kTls12Ciphers =
    "ECDHE-ECDSA-AES128-GCM-SHA256:ECDHE-RSA-AES128-GCM-SHA256:ECDHE-ECDSA-AES256-GCM-SHA384:"
    "ECDHE-RSA-AES256-GCM-SHA384:ECDHE-ECDSA-CHACHA20-POLY1305:ECDHE-RSA-CHACHA20-POLY1305";

TlsContext::TlsContext(const std::string& cert_file, const std::string& key_file) {
  ERR_clear_error();
  ctx_ = SSL_CTX_new(TLS_server_method());
  if (!ctx_) throw IoError("cannot set up TLS: " + tlsError());
  auto fail = [&](const std::string& what) {
    const std::string reason = tlsError();
    SSL_CTX_free(ctx_);
    ctx_ = nullptr;
    throw IoError("cannot use " + what + ": " + reason);
  };
  if (SSL_CTX_set_min_proto_version(ctx_, TLS1_2_VERSION) != 1 || SSL_CTX_set_cipher_list(ctx_, kTls12Ciphers) != 1)
    fail("TLS 1.2 with forward secrecy");
  SSL_CTX_set_options(ctx_, SSL_OP_NO_COMPRESSION | SSL_OP_NO_RENEGOTIATION | SSL_OP_CIPHER_SERVER_PREFERENCE);
  // A write may return having sent part (httplib writes until all is out);
  // an idle keep-alive connection gives its buffers back.
  SSL_CTX_set_mode(ctx_, SSL_MODE_ENABLE_PARTIAL_WRITE | SSL_MODE_RELEASE_BUFFERS);
  // An encrypted key fails here: OpenSSL would ask for its pass phrase on
  // the terminal and the server would hang.
  SSL_CTX_set_default_passwd_cb(ctx_, [](char*, int, int, void*) { return 0; });
  if (SSL_CTX_use_certificate_chain_file(ctx_, cert_file.c_str()) != 1) fail("the TLS certificate '" + cert_file + "'");
  if (SSL_CTX_use_PrivateKey_file(ctx_, key_file.c_str(), SSL_FILETYPE_PEM) != 1)
    fail("the TLS key '" + key_file + "' (a key with a pass phrase is not supported)");
  if (SSL_CTX_check_private_key(ctx_) != 1) fail("the TLS key '" + key_file + "' (it does not match the certificate)");
  X509* cert = SSL_CTX_get0_certificate(ctx_);
  char subject[256] = "?";
  X509_NAME_oneline(X509_get_subject_name(cert), subject, sizeof subject);
  const ASN1_TIME* until = X509_get0_notAfter(cert);
  BIO* text = BIO_new(BIO_s_mem());
  ASN1_TIME_print(text, until);
  char* printed = nullptr;
  const long length = BIO_get_mem_data(text, &printed);
  const std::string expiry = length > 0 ? std::string(printed, static_cast<std::size_t>(length)) : "?";
  BIO_free(text);
  if (X509_cmp_current_time(until) < 0) {
    log()->warn("the TLS certificate {} ({}) expired on {}: clients that check it will refuse it", subject, cert_file,
                expiry);
  } else {
    log()->info("TLS certificate {} ({}), valid until {}", subject, cert_file, expiry);
  }
  ERR_clear_error();
}

TlsContext::~TlsContext() { SSL_CTX_free(ctx_); }

void GuardedServer::stopWithin(std::chrono::milliseconds grace) {
  const auto at = std::chrono::steady_clock::now() + grace;
  hard_stop_.store(at.time_since_epoch().count());
  stop();
}

bool GuardedServer::process_and_close_socket(socket_t sock) {
  auto running = [this] { return svr_sock_ != INVALID_SOCKET; };
  auto hard_stop = [this] { return Clock::time_point(Clock::duration(hard_stop_.load())); };
  DeadlineStream stream(
      sock,
      std::chrono::seconds(write_timeout_sec_) +
          std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::microseconds(write_timeout_usec_)),
      running, hard_stop);
  bool ok = false;
  // A TLS connection's first bytes are its handshake: they come within the
  // keep-alive wait, as a first request would, and it ends within the
  // request deadline.
  bool unread = false;  // the last answer went out before its request was read whole
  bool ready = !tls_ || (stream.waitForRequest(std::chrono::seconds(keep_alive_timeout_sec_)) &&
                         stream.startTls(*tls_, limits_.request_deadline));
  for (std::size_t left = ready ? keep_alive_max_count_ : 0; left > 0; --left) {
    if (!stream.waitForRequest(std::chrono::seconds(keep_alive_timeout_sec_))) break;
    stream.startRequest(limits_);
    bool close_connection = left == 1 || !running();
    bool connection_closed = false;
    t_close_after_response = false;
    ok = process_request(stream, close_connection, connection_closed, nullptr);
    unread = t_close_after_response || stream.cutShort();
    if (!ok || connection_closed || close_connection || unread) break;
  }
  t_close_after_response = false;
  stream.endTls();
  if (unread) stream.linger(kLinger);
  ::shutdown(sock, SHUT_RDWR);
  ::close(sock);
  return ok;
}

}  // namespace kvp::server
