#include "anatex/io/http_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <list>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "anatex/core/error.h"

namespace fs = std::filesystem;

namespace anatex {

namespace {

bool endsWith(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}

std::string lower(std::string s) {
  for (char& c : s)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return s;
}

bool sendAll(int fd, const char* p, std::size_t n) {
  while (n > 0) {
    ssize_t w = ::send(fd, p, n, MSG_NOSIGNAL);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

int hexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Percent-decodes; false on a malformed escape.
bool percentDecode(const std::string& in, std::string& out) {
  out.clear();
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (in[i] != '%') {
      out += in[i];
      continue;
    }
    if (i + 2 >= in.size()) return false;
    int h = hexValue(in[i + 1]), l = hexValue(in[i + 2]);
    if (h < 0 || l < 0) return false;
    out += static_cast<char>(h * 16 + l);
    i += 2;
  }
  return true;
}

const char* reason(int status) {
  switch (status) {
    case 200: return "OK";
    case 400: return "Bad Request";
    case 403: return "Forbidden";
    case 404: return "Not Found";
    case 405: return "Method Not Allowed";
    default: return "Internal Server Error";
  }
}

bool sendStatus(int fd, int status, bool head) {
  std::string body = fmt::format("{} {}\n", status, reason(status));
  std::string h = fmt::format(
      "HTTP/1.1 {} {}\r\nContent-Type: text/plain; charset=utf-8\r\nContent-Length: {}\r\n"
      "Cache-Control: no-store\r\nConnection: close\r\n{}\r\n",
      status, reason(status), body.size(), status == 405 ? "Allow: GET, HEAD\r\n" : "");
  if (!head) h += body;
  sendAll(fd, h.data(), h.size());
  return true;
}

// The path under root for a request target, or an HTTP status (403/404/400) in `status`.
fs::path resolve(const fs::path& canonicalRoot, const std::string& target, int& status) {
  std::string raw = target.substr(0, target.find_first_of("?#"));
  std::string path;
  if (raw.empty() || raw[0] != '/' || !percentDecode(raw, path)) {
    status = 400;
    return {};
  }
  fs::path rel;
  std::size_t start = 1;
  while (start <= path.size()) {
    std::size_t end = path.find('/', start);
    if (end == std::string::npos) end = path.size();
    std::string seg = path.substr(start, end - start);
    if (seg == ".." || seg.find('\\') != std::string::npos || seg.find('\0') != std::string::npos ||
        (!seg.empty() && seg[0] == '.')) {  // "..", hidden files (e.g. OutputDir's staging folder)
      status = 403;
      return {};
    }
    if (!seg.empty()) rel /= seg;
    start = end + 1;
  }
  fs::path full = canonicalRoot / rel;
  std::error_code ec;
  if (fs::is_directory(full, ec)) full /= "index.html";
  if (!fs::exists(full, ec)) {
    status = 404;
    return {};
  }
  fs::path canon = fs::canonical(full, ec);
  if (ec) {
    status = 404;
    return {};
  }
  // Symbolic links must stay inside the root.
  auto [r, c] = std::mismatch(canonicalRoot.begin(), canonicalRoot.end(), canon.begin(), canon.end());
  if (r != canonicalRoot.end() || !fs::is_regular_file(canon, ec)) {
    status = 403;
    return {};
  }
  status = 200;
  return canon;
}

// Answers one request; false when none came (closed, or timed out: a browser's unused preconnect).
bool handle(int fd, const fs::path& canonicalRoot) {
  std::string req;
  char buf[4096];
  while (req.find("\r\n\r\n") == std::string::npos && req.size() < 16384) {
    ssize_t r = ::recv(fd, buf, sizeof buf, 0);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    req.append(buf, static_cast<std::size_t>(r));
  }
  const HttpAnswer answer = answerRequest(req, canonicalRoot);
  if (answer.status != 200) return sendStatus(fd, answer.status, answer.head);
  int in = ::open(answer.file.c_str(), O_RDONLY | O_CLOEXEC);
  struct stat st {};
  if (in < 0 || ::fstat(in, &st) != 0) {
    if (in >= 0) ::close(in);
    return sendStatus(fd, 404, answer.head);
  }
  std::string h = fmt::format(
      "HTTP/1.1 200 OK\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-store\r\n"
      "Connection: close\r\n\r\n",
      contentTypeFor(answer.file), static_cast<long long>(st.st_size));
  if (sendAll(fd, h.data(), h.size()) && !answer.head) {
    std::vector<char> chunk(1 << 16);
    for (;;) {
      ssize_t r = ::read(in, chunk.data(), chunk.size());
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0 || !sendAll(fd, chunk.data(), static_cast<std::size_t>(r))) break;
    }
  }
  ::close(in);
  return true;
}

}  // namespace

HttpAnswer answerRequest(const std::string& request, const fs::path& canonicalRoot) {
  HttpAnswer a;
  const std::string line = request.substr(0, request.find("\r\n"));
  const std::size_t s1 = line.find(' '), s2 = line.rfind(' ');
  if (s1 == std::string::npos || s2 == s1) return a;  // 400
  const std::string method = line.substr(0, s1), target = line.substr(s1 + 1, s2 - s1 - 1);
  a.head = method == "HEAD";
  if (method != "GET" && !a.head) {
    a.status = 405;
    return a;
  }
  a.file = resolve(canonicalRoot, target, a.status);
  return a;
}

std::string contentTypeFor(const fs::path& file) {
  std::string n = lower(file.filename().string());
  if (endsWith(n, ".html") || endsWith(n, ".htm")) return "text/html; charset=utf-8";
  if (endsWith(n, ".js") || endsWith(n, ".mjs")) return "text/javascript; charset=utf-8";
  if (endsWith(n, ".json") || endsWith(n, ".map")) return "application/json";
  if (endsWith(n, ".css")) return "text/css; charset=utf-8";
  if (endsWith(n, ".txt") || endsWith(n, ".md")) return "text/plain; charset=utf-8";
  if (endsWith(n, ".png")) return "image/png";
  if (endsWith(n, ".svg")) return "image/svg+xml";
  if (endsWith(n, ".gz")) return "application/gzip";  // .nii.gz and friends: no Content-Encoding
  return "application/octet-stream";                  // .nii, .nrrd, .mha, ...
}

struct HttpServer::Impl {
  struct Conn {
    std::thread thread;
    std::shared_ptr<std::atomic<bool>> done;
  };
  std::list<Conn> conns;
  std::mutex mutex;
  std::set<int> openFds;

  void reap(bool all) {
    for (auto it = conns.begin(); it != conns.end();) {
      if (all || it->done->load()) {
        it->thread.join();
        it = conns.erase(it);
      } else {
        ++it;
      }
    }
  }
};

HttpServer::HttpServer(fs::path root, int port, const std::string& host) : root_(std::move(root)) {
  std::error_code ec;
  if (!fs::is_directory(root_, ec)) fail("{}: no such folder to serve", root_.string());
  if (port < 0 || port > 65535) fail("--port {}: must be in 0..65535", port);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  if (::inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1) fail("{}: not a numeric IPv4 address", host);
  fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) fail("--port {}: cannot create a socket ({})", port, std::strerror(errno));
  int one = 1;
  ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd_, 64) != 0) {
    int e = errno;
    ::close(fd_);
    fd_ = -1;
    fail("--port {}: cannot listen on {}:{} ({})", port, host, port, std::strerror(e));
  }
  socklen_t len = sizeof addr;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  impl_ = std::make_unique<Impl>();
}

HttpServer::~HttpServer() {
  stop();
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    for (int fd : impl_->openFds) ::shutdown(fd, SHUT_RDWR);  // wake threads blocked in recv/send
  }
  impl_->reap(true);
  if (fd_ >= 0) ::close(fd_);
}

void HttpServer::serve() {
  fs::path canonicalRoot = fs::canonical(root_);
  while (!stop_.load()) {
    impl_->reap(false);
    pollfd p{fd_, POLLIN, 0};
    int r = ::poll(&p, 1, 200);
    if (r <= 0) continue;  // timeout, or EINTR from a signal: re-check the flag
    int c = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (c < 0) continue;
    timeval tv{10, 0};
    ::setsockopt(c, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    ::setsockopt(c, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
    {
      std::lock_guard<std::mutex> lock(impl_->mutex);
      impl_->openFds.insert(c);
    }
    auto done = std::make_shared<std::atomic<bool>>(false);
    Impl* impl = impl_.get();
    std::atomic<long>* served = &served_;
    impl_->conns.push_back({std::thread([c, canonicalRoot, done, impl, served] {
                              if (handle(c, canonicalRoot)) served->fetch_add(1);
                              {
                                std::lock_guard<std::mutex> lock(impl->mutex);
                                impl->openFds.erase(c);
                              }
                              ::close(c);
                              done->store(true);
                            }),
                            done});
  }
}

}  // namespace anatex
