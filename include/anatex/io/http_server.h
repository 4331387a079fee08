#pragma once
// A tiny static-file HTTP/1.1 server for `anatex view` (POSIX sockets, no dependencies):
// serves the files under one root folder, read-only, to a browser on this machine.
//
// Behaviour:
//  * GET and HEAD only (others: 405). One request per connection ("Connection: close");
//    each connection is handled on its own thread, with a 10 s receive timeout.
//  * The URL path is percent-decoded and the query string dropped. Paths holding a ".."
//    segment, a backslash or a NUL are refused (403) before the file system is touched;
//    so are symbolic links that lead outside the root and anything that is not a regular
//    file or a folder. A folder serves its index.html.
//  * Content-Type from the file ending (contentTypeFor). Compressed volumes (.nii.gz, .gz)
//    are sent as application/gzip with no Content-Encoding, so the browser hands the
//    bytes to niivue unchanged.
//  * Missing files: 404. Responses carry "Cache-Control: no-store".
// Errors: the constructor throws anatex::Error naming the root or the port (root missing,
// port in use, cannot bind). Errors on single connections are not reported.
#include <atomic>
#include <filesystem>
#include <memory>
#include <string>

namespace anatex {

// "text/html; charset=utf-8", "text/javascript", "application/gzip", ... ; an
// unknown ending gives "application/octet-stream".
std::string contentTypeFor(const std::filesystem::path& file);

// What the server answers to one request, decided from its bytes (the request line and
// headers; anything after them is ignored) before any file is opened: 200 with the file
// to send, 400 (no "METHOD TARGET VERSION" line, a target not starting with '/', a bad
// percent escape), 403 (a "..", hidden, backslash or NUL segment; a link leading outside
// the root; not a regular file), 404 (missing) or 405 (a method other than GET and HEAD).
// canonicalRoot must be std::filesystem::canonical of the served folder. The HttpServer
// calls it for every request; it is pure apart from looking at the file system.
struct HttpAnswer {
  int status = 400;
  bool head = false;           // a HEAD request: headers only
  std::filesystem::path file;  // status 200: the canonical path, a regular file under the root
};
HttpAnswer answerRequest(const std::string& request, const std::filesystem::path& canonicalRoot);

class HttpServer {
 public:
  // Binds and listens on host:port (host a numeric IPv4 address, "127.0.0.1" by
  // default: local only). port 0 picks a free port; see port().
  HttpServer(std::filesystem::path root, int port, const std::string& host = "127.0.0.1");
  // Stops and joins the connection threads; serve() must have returned (call stop() and
  // join the thread running serve() first).
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  int port() const { return port_; }
  const std::filesystem::path& root() const { return root_; }

  // Accepts and answers connections until stop() is called (from another thread or a
  // signal handler: it only sets a flag, which is checked every 200 ms).
  void serve();
  void stop() { stop_.store(true); }

  // The number of requests answered so far (any status).
  long requestsServed() const { return served_.load(); }

 private:
  struct Impl;
  std::filesystem::path root_;
  int port_ = 0;
  int fd_ = -1;
  std::atomic<bool> stop_{false};
  std::atomic<long> served_{0};
  std::unique_ptr<Impl> impl_;
};

}  // namespace anatex
