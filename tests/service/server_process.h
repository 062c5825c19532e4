#pragma once
// The real kvp-server binary as a child process of a test: started on a free
// port (--listen 127.0.0.1:0 --port-file), stopped with a signal, its exit
// status collected. The service tests talk to it over loopback.

#include <signal.h>
#include <sys/prctl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace kvp::test {

inline std::string sourcePath(const std::string& rel) { return std::string(KVP_SOURCE_DIR) + "/" + rel; }

inline std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A fresh, empty folder under the system temporary folder, unique per process.
inline std::filesystem::path freshDir(const std::string& name) {
  auto p = std::filesystem::temp_directory_path() / ("kvp_service_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

class ServerProcess {
 public:
  // Starts kvp-server with `args` (plus the listen and port-file flags) and
  // waits until it listens. @throws std::runtime_error if it does not.
  explicit ServerProcess(std::vector<std::string> args, const std::filesystem::path& dir) {
    port_file_ = (dir / "port").string();
    std::filesystem::remove(port_file_);
    // Tests that do not say where the store is get one of their own in `dir`
    // (the default file in ~/.local/state is one per user: servers of tests
    // that run side by side would share it).
    bool has_store = false;
    for (const auto& a : args) has_store = has_store || a == "--store";
    if (!has_store) args.insert(args.end(), {"--store", "sqlite:" + (dir / "kvp.db").string()});
    args.insert(args.begin(), KVP_SERVER_BIN);
    args.insert(args.end(), {"--listen", "127.0.0.1:0", "--port-file", port_file_});
    log_ = (dir / "server.log").string();
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      // Dies with the test: a test that crashes must not leave a server
      // behind (ctest would wait for its output forever).
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      FILE* f = std::freopen(log_.c_str(), "w", stderr);
      (void)f;
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (std::chrono::steady_clock::now() < end) {
      std::ifstream in(port_file_);
      if (in >> port_) return;
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        throw std::runtime_error("kvp-server exited at start: " + readFile(log_));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    throw std::runtime_error("kvp-server did not start listening: " + readFile(log_));
  }

  ~ServerProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  int port() const { return port_; }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  pid_t pid() const { return pid_; }
  std::string log() const { return readFile(log_); }

  void signal(int sig) { ::kill(pid_, sig); }
  // Waits for the process to end (at most `timeout_s`); its exit code, or
  // -1 on timeout, 128+N when killed by signal N.
  int wait(double timeout_s) {
    auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<int>(timeout_s * 1000));
    while (std::chrono::steady_clock::now() < end) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
  int port_ = 0;
  std::string port_file_, log_;
};

}  // namespace kvp::test
