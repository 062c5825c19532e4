// Hostile HTTP clients against the real kvp-server: silent connections, a
// request that trickles in a byte at a time, chunked bodies past the limit, a
// declared length past the limit, a body sent to the wrong token. Each test
// checks the answer the client gets and that /v1/health is still answered
// meanwhile. Raw sockets: an HTTP library would not misbehave on purpose.
// Every test runs over plain HTTP and over TLS (OpenSSL in the test, no
// certificate check); a handshake that trickles in is TLS's own.

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <poll.h>
#include <sys/socket.h>

#include <chrono>
#include <csignal>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "server_process.h"

namespace kvp::test {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::string kToken = "hostile-test-token";

// A loopback TCP connection to the server; closed with the object.
class Socket {
 public:
  explicit Socket(int port) : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    if (fd_ < 0) throw std::runtime_error("socket failed");
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      ::close(fd_);
      throw std::runtime_error("connect failed");
    }
  }
  virtual ~Socket() { ::close(fd_); }
  Socket(const Socket&) = delete;
  Socket& operator=(const Socket&) = delete;

  // False once the server has closed its side (or the send failed).
  bool send(const std::string& data) {
    std::size_t done = 0;
    while (done < data.size()) {
      ssize_t n = sendSome(data.data() + done, data.size() - done);
      if (n <= 0) return false;
      done += static_cast<std::size_t>(n);
    }
    return true;
  }
  // Reads until the answer's headers and `Content-Length` bytes of body are
  // in, the server closes, or `timeout` passes; what arrived.
  std::string answer(std::chrono::milliseconds timeout) {
    return readUntil(timeout, [](const std::string& in) {
      auto head = in.find("\r\n\r\n");
      if (head == std::string::npos) return false;
      auto cl = in.find("Content-Length: ");
      return cl != std::string::npos && cl < head && in.size() >= head + 4 + std::stoul(in.substr(cl + 16));
    });
  }
  // Reads until `done(what arrived)`, the server closes, or `timeout` passes.
  template <class Done>
  std::string readUntil(std::chrono::milliseconds timeout, Done done) {
    std::string in;
    auto end = Clock::now() + timeout;
    for (;;) {
      if (done(in)) return in;
      if (!readable(end)) return in;
      char buf[4096];
      ssize_t n = recvSome(buf, sizeof buf);
      if (n <= 0) return in;
      in.append(buf, static_cast<std::size_t>(n));
    }
  }
  // True when the server closed the connection within `timeout` (bytes it
  // sends first are skipped).
  bool closedWithin(std::chrono::milliseconds timeout) {
    auto end = Clock::now() + timeout;
    for (;;) {
      if (!readable(end)) return false;
      char buf[4096];
      if (recvSome(buf, sizeof buf) <= 0) return true;
    }
  }

 protected:
  virtual ssize_t sendSome(const char* data, std::size_t size) { return ::send(fd_, data, size, MSG_NOSIGNAL); }
  virtual ssize_t recvSome(char* into, std::size_t size) { return ::recv(fd_, into, size, 0); }
  virtual bool pending() const { return false; }  // bytes received and not read yet
  int fd() const { return fd_; }

 private:
  // Whether there is something to read (or the end) before `end`.
  bool readable(Clock::time_point end) const {
    if (pending()) return true;
    auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count();
    if (left <= 0) return false;
    pollfd p{fd_, POLLIN, 0};
    return ::poll(&p, 1, static_cast<int>(left)) > 0;
  }

  int fd_;
};

// A TLS connection to the server: the handshake in the constructor (the
// server's certificate is not checked: the tests' own, self-signed).
class TlsSocket final : public Socket {
 public:
  // With `tls12_ciphers`: TLS 1.2 at most, offering only those suites.
  explicit TlsSocket(int port, const char* tls12_ciphers = nullptr)
      : Socket(port), ctx_(SSL_CTX_new(TLS_client_method())) {
    if (ctx_ && tls12_ciphers) {
      SSL_CTX_set_max_proto_version(ctx_, TLS1_2_VERSION);
      SSL_CTX_set_cipher_list(ctx_, tls12_ciphers);
    }
    if (!ctx_ || !(ssl_ = SSL_new(ctx_)) || SSL_set_fd(ssl_, fd()) != 1 || SSL_connect(ssl_) != 1) {
      free();
      throw std::runtime_error("TLS handshake failed");
    }
  }
  ~TlsSocket() override { free(); }

 protected:
  ssize_t sendSome(const char* data, std::size_t size) override {
    return SSL_write(ssl_, data, static_cast<int>(size));
  }
  ssize_t recvSome(char* into, std::size_t size) override { return SSL_read(ssl_, into, static_cast<int>(size)); }
  bool pending() const override { return SSL_pending(ssl_) > 0; }

 private:
  void free() {
    if (ssl_) SSL_free(ssl_);
    if (ctx_) SSL_CTX_free(ctx_);
    ssl_ = nullptr;
    ctx_ = nullptr;
    ERR_clear_error();
  }

  SSL_CTX* ctx_;
  SSL* ssl_ = nullptr;
};

std::string statusLine(const std::string& answer) { return answer.substr(0, answer.find("\r\n")); }

// The parameter: over TLS.
class HostileHttpTest : public ::testing::TestWithParam<bool> {
 protected:
  void SetUp() override {
    std::signal(SIGPIPE, SIG_IGN);  // OpenSSL writes to a socket the server may have closed
    dir_ = freshDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::ofstream(dir_ / "token") << kToken << "\n";
    if (GetParam()) {
      const std::string make = "openssl req -x509 -newkey rsa:2048 -nodes -subj /CN=localhost -days 1 -keyout " +
                               (dir_ / "key.pem").string() + " -out " + (dir_ / "cert.pem").string() +
                               " > /dev/null 2>&1";
      ASSERT_EQ(std::system(make.c_str()), 0) << "openssl could not make a test certificate";
    }
    // A small body limit and a short request deadline keep the tests short.
    server_ = std::make_unique<ServerProcess>(serverArgs(2000), dir_);
  }
  // A request deadline (and write timeout) of 120 s and a drain of 1 s.
  std::vector<std::string> slowServerArgs() const {
    std::vector<std::string> args = serverArgs(120000);
    args.insert(args.end(), {"--drain-timeout-ms", "1000"});
    return args;
  }
  std::vector<std::string> serverArgs(int request_timeout_ms) const {
    std::vector<std::string> args{"--model-root",
                                  sourcePath("models"),
                                  "--token-file",
                                  (dir_ / "token").string(),
                                  "--log-level",
                                  "warn",
                                  "--max-body-bytes",
                                  std::to_string(kLimit),
                                  "--request-timeout-ms",
                                  std::to_string(request_timeout_ms),
                                  "--threads",
                                  "4"};
    if (GetParam()) {
      for (const char* file : {"cert", "key"}) {
        args.push_back(std::string("--tls-") + file);
        args.push_back((dir_ / (std::string(file) + ".pem")).string());
      }
    }
    return args;
  }
  void TearDown() override {
    server_.reset();
    std::error_code ec;
    if (!::getenv("KVP_KEEP")) fs::remove_all(dir_, ec);
  }

  // A new connection, plain or TLS as the test runs.
  std::unique_ptr<Socket> connect() {
    if (GetParam()) return std::make_unique<TlsSocket>(server_->port());
    return std::make_unique<Socket>(server_->port());
  }

  // One health probe on a new connection: its status line, or "" when no
  // answer came within `timeout`.
  std::string health(std::chrono::milliseconds timeout = std::chrono::milliseconds(5000)) {
    auto s = connect();
    if (!s->send("GET /v1/health HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")) return "";
    return statusLine(s->answer(timeout));
  }

  static constexpr std::size_t kLimit = 1u << 20;
  fs::path dir_;
  std::unique_ptr<ServerProcess> server_;
};

TEST_P(HostileHttpTest, SilentConnectionsDoNotStarveHealth) {
  // 200 connections that never send a byte. Served a thread each, they used
  // to queue the probes behind them for tens of seconds.
  std::vector<std::unique_ptr<Socket>> silent;
  for (int i = 0; i < 200; ++i) silent.push_back(std::make_unique<Socket>(server_->port()));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  for (int i = 0; i < 10; ++i) EXPECT_EQ(health(), "HTTP/1.1 200 OK") << "probe " << i;
}

TEST_P(HostileHttpTest, ARequestTricklingInIsCutAtTheDeadline) {
  // One byte every 200 ms: each read is quick, the request never ends. The
  // whole request must be in within 2 s (--request-timeout-ms).
  auto s = connect();
  ASSERT_TRUE(s->send("GET /v1/health HTTP/1.1\r\n"));
  auto start = Clock::now();
  bool cut = false;
  while (Clock::now() - start < std::chrono::seconds(20)) {
    if (!s->send("X")) {
      cut = true;
      break;
    }
    if (s->closedWithin(std::chrono::milliseconds(200))) {
      cut = true;
      break;
    }
  }
  EXPECT_TRUE(cut) << "the server still reads a request that started 20 s ago";
  EXPECT_EQ(health(), "HTTP/1.1 200 OK");
}

TEST_P(HostileHttpTest, AChunkedBodyPastTheLimitIs413) {
  auto s = connect();
  ASSERT_TRUE(s->send("POST /v1/plan HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + kToken +
                      "\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n"));
  // 4 MiB in 64 KiB chunks; the server may stop reading (and close) early.
  std::string chunk(64u << 10, ' ');
  char size[32];
  std::snprintf(size, sizeof size, "%zx\r\n", chunk.size());
  for (int i = 0; i < 64; ++i) {
    if (!s->send(size + chunk + "\r\n")) break;
  }
  s->send("0\r\n\r\n");
  std::string answer = s->answer(std::chrono::seconds(10));
  EXPECT_EQ(statusLine(answer), "HTTP/1.1 413 Payload Too Large") << answer.substr(0, 300);
  EXPECT_NE(answer.find("too_large"), std::string::npos) << answer.substr(0, 300);
  EXPECT_EQ(health(), "HTTP/1.1 200 OK");
}

TEST_P(HostileHttpTest, ADeclaredLengthPastTheLimitIs413BeforeTheBody) {
  // The body never comes: the answer must not wait for it.
  auto s = connect();
  ASSERT_TRUE(s->send("POST /v1/plan HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + kToken +
                      "\r\nContent-Type: application/json\r\nContent-Length: 104857600\r\n\r\n{\"dom"));
  std::string answer = s->answer(std::chrono::seconds(1));
  EXPECT_EQ(statusLine(answer), "HTTP/1.1 413 Payload Too Large") << answer.substr(0, 300);
  EXPECT_TRUE(s->closedWithin(std::chrono::seconds(1))) << "the connection stays open with the body unread";
  EXPECT_EQ(health(), "HTTP/1.1 200 OK");
}

TEST_P(HostileHttpTest, AWrongTokenIs401BeforeTheBody) {
  // A body of a few MiB would be read and dropped first (clients that stop
  // at a write error would not see the answer otherwise); 100 MB is not.
  auto s = connect();
  ASSERT_TRUE(
      s->send("POST /v1/plan HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer wrong\r\nContent-Type: "
              "application/json\r\nContent-Length: 104857600\r\n\r\n"));
  std::string answer = s->answer(std::chrono::seconds(1));
  EXPECT_EQ(statusLine(answer), "HTTP/1.1 401 Unauthorized") << answer.substr(0, 300);
  EXPECT_TRUE(s->closedWithin(std::chrono::seconds(1)));
}

TEST_P(HostileHttpTest, AKeepAliveConnectionServesRequestsInTurn) {
  // The guarded connection keeps keep-alive and pipelining working: two
  // requests in one write, two answers in order.
  auto s = connect();
  ASSERT_TRUE(
      s->send("GET /v1/health HTTP/1.1\r\nHost: x\r\n\r\nGET /v1/version HTTP/1.1\r\nHost: x\r\nAuthorization: "
              "Bearer " +
              kToken + "\r\n\r\n"));
  std::string both = s->readUntil(std::chrono::seconds(5), [](const std::string& in) {
    return in.find("\"status\"") != std::string::npos && in.find("\"version\"") != std::string::npos;
  });
  EXPECT_EQ(statusLine(both), "HTTP/1.1 200 OK");
  auto status = both.find("\"status\""), version = both.find("\"version\"");
  ASSERT_NE(status, std::string::npos) << both;
  ASSERT_NE(version, std::string::npos) << both;
  EXPECT_LT(status, version) << "answers out of order: " << both;
  EXPECT_NE(both.find("HTTP/1.1 200 OK", both.find("\r\n\r\n")), std::string::npos) << both;
}

TEST_P(HostileHttpTest, AClientThatNeverReadsIsCutAtTheWriteTimeout) {
  // A thousand requests for the viewer's script in one write (20 MB of
  // answers, far more than the socket buffers hold), and nothing read for
  // 8 s: the server's writes stall, and 2 s (--request-timeout-ms) without
  // progress end the connection before the answers do.
  auto s = connect();
  std::string requests;
  for (int i = 0; i < 1000; ++i) requests += "GET /ui/viewer.js HTTP/1.1\r\nHost: x\r\n\r\n";
  ASSERT_TRUE(s->send(requests));
  std::this_thread::sleep_for(std::chrono::seconds(8));
  EXPECT_EQ(health(), "HTTP/1.1 200 OK");
  int answers = 0;
  const std::string all = s->readUntil(std::chrono::seconds(60), [&](const std::string&) { return false; });
  for (auto at = all.find("HTTP/1.1 200 OK"); at != std::string::npos; at = all.find("HTTP/1.1 200 OK", at + 1))
    ++answers;
  EXPECT_GT(answers, 0) << "the viewer's script was not served";
  EXPECT_LT(answers, 1000) << "every answer went out to a client that read nothing for 8 s";
}

TEST_P(HostileHttpTest, AStalledRequestDoesNotHoldUpTheShutdown) {
  // Half a request line, then nothing, with a request deadline of 120 s: on
  // SIGTERM a request under way has the drain (1 s here) and 5 s more, and
  // the server ends well before the deadline.
  server_.reset();
  server_ = std::make_unique<ServerProcess>(slowServerArgs(), dir_);
  auto s = connect();
  ASSERT_TRUE(s->send("GET /v1/hea"));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  server_->signal(SIGTERM);
  EXPECT_EQ(server_->wait(60), 0) << "still running 60 s after SIGTERM: " << server_->log();
}

TEST_P(HostileHttpTest, AClientThatNeverReadsDoesNotHoldUpTheShutdown) {
  // As above, with a write timeout of 120 s: on SIGTERM the stalled write
  // gives up at the end of the drain and its 5 s, well before the timeout.
  server_.reset();
  server_ = std::make_unique<ServerProcess>(slowServerArgs(), dir_);
  auto s = connect();
  std::string requests;
  for (int i = 0; i < 1000; ++i) requests += "GET /ui/viewer.js HTTP/1.1\r\nHost: x\r\n\r\n";
  ASSERT_TRUE(s->send(requests));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  server_->signal(SIGTERM);
  EXPECT_EQ(server_->wait(60), 0) << "still running 60 s after SIGTERM: " << server_->log();
}

INSTANTIATE_TEST_SUITE_P(Transport, HostileHttpTest, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& info) { return info.param ? "Tls" : "Plain"; });

// TLS's own: the handshake, which comes before any request.
class HostileTlsTest : public HostileHttpTest {};

TEST_P(HostileTlsTest, AHandshakeTricklingInIsCutAtTheDeadline) {
  // A TLS record header announcing a 256-byte handshake message, then its
  // bytes one every 200 ms: OpenSSL waits for the whole record, and the
  // handshake, like a request, must be over within 2 s.
  Socket s(server_->port());
  ASSERT_TRUE(s.send(std::string("\x16\x03\x01\x01\x00\x01", 6)));
  auto start = Clock::now();
  bool cut = false;
  while (!cut && Clock::now() - start < std::chrono::seconds(20)) {
    cut = !s.send(std::string(1, '\0')) || s.closedWithin(std::chrono::milliseconds(200));
  }
  EXPECT_TRUE(cut) << "the server still reads a handshake that started 20 s ago";
  EXPECT_EQ(health(), "HTTP/1.1 200 OK");
}

TEST_P(HostileTlsTest, Tls12WithoutForwardSecrecyIsRefused) {
  // Static RSA key exchange with CBC and SHA-1 is refused; ECDHE with GCM is
  // served.
  EXPECT_THROW(TlsSocket(server_->port(), "AES128-SHA"), std::runtime_error);
  TlsSocket good(server_->port(), "ECDHE-RSA-AES128-GCM-SHA256");
  ASSERT_TRUE(good.send("GET /v1/health HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"));
  EXPECT_EQ(statusLine(good.answer(std::chrono::seconds(5))), "HTTP/1.1 200 OK");
}

INSTANTIATE_TEST_SUITE_P(Transport, HostileTlsTest, ::testing::Values(true),
                         [](const ::testing::TestParamInfo<bool>&) { return "Tls"; });

}  // namespace
}  // namespace kvp::test
