// The web viewer (render/viewer.h, io/http_server.h, `anatex view`): the RGBA overlay rule,
// the page text, the static-file server (content types, refused paths), the command's
// outputs and errors, and an end-to-end headless-Chromium screenshot that shows the textured
// overlay (and a control without it that shows none). The browser test skips, with a
// message, when chromium or the npm-installed niivue is missing.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "anatex/core/error.h"
#include "anatex/io/http_server.h"
#include "anatex/io/image_io.h"
#include "anatex/io/png_io.h"
#include "anatex/render/viewer.h"
#include "harness.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace anatex;

namespace {

std::string readText(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

// ------------------------------------------------------------------ processes

// Runs argv in its own process group with stdout/stderr to `log`; returns the pid. The
// child gets SIGKILL when this process dies (e.g. a ctest timeout), so no server or browser
// outlives the test. Call from the main thread only: ITK's fork handlers deadlock when two
// threads fork at once, and the death signal follows the forking thread.
pid_t spawn(const std::vector<std::string>& argv, const fs::path& log, const std::vector<std::string>& env = {}) {
  pid_t pid = ::fork();
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    for (const auto& e : env) ::putenv(const_cast<char*>(e.c_str()));
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  if (pid > 0) ::setpgid(pid, pid);  // also here: no race with a kill(-pid) right after
  return pid;
}

// Waits up to `seconds`; on timeout kills the whole process group and returns -1.
int waitFor(pid_t pid, double seconds) {
  auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  for (;;) {
    int st = 0;
    pid_t r = ::waitpid(pid, &st, WNOHANG);
    if (r == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    if (r < 0) return -2;
    if (std::chrono::steady_clock::now() > end) {
      ::kill(-pid, SIGKILL);
      ::waitpid(pid, &st, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

struct CliRun {
  int rc = -1;
  std::string log;
};
CliRun runCli(const std::vector<std::string>& args, const fs::path& log, const std::vector<std::string>& env = {},
           double seconds = 60) {
  std::vector<std::string> argv{ANATEX_CLI};
  argv.insert(argv.end(), args.begin(), args.end());
  CliRun r;
  r.rc = waitFor(spawn(argv, log, env), seconds);
  r.log = readText(log);
  return r;
}

// `anatex view DIR --port 0` in the background; stopped with SIGTERM (and, failing that,
// SIGKILL) when it goes out of scope.
struct ServerProcess {
  pid_t pid = -1;
  std::string url;
  int exitCode = -100;
  ServerProcess(const fs::path& dir, const fs::path& log) {
    pid = spawn({ANATEX_CLI, "view", dir.string(), "--port", "0"}, log);
    auto end = std::chrono::steady_clock::now() + std::chrono::seconds(15);
    while (std::chrono::steady_clock::now() < end) {
      std::string s = readText(log);
      std::size_t p = s.find("http://");
      if (p != std::string::npos && s.find('\n', p) != std::string::npos) {
        url = s.substr(p, s.find('\n', p) - p);
        return;
      }
      int st = 0;
      if (::waitpid(pid, &st, WNOHANG) == pid) {
        pid = -1;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  int stop() {
    if (pid > 0) {
      ::kill(pid, SIGTERM);
      exitCode = waitFor(pid, 5);
      pid = -1;
    }
    return exitCode;
  }
  ~ServerProcess() { stop(); }
};

// ------------------------------------------------------------------ http

struct Response {
  int status = 0;
  std::string headers, body;
};
Response httpGet(int port, const std::string& target, const std::string& method = "GET") {
  Response r;
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  ::inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return r;
  }
  std::string req = method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  ::send(fd, req.data(), req.size(), MSG_NOSIGNAL);
  std::string all;
  char buf[8192];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) all.append(buf, n);
  ::close(fd);
  std::size_t sep = all.find("\r\n\r\n");
  if (all.rfind("HTTP/1.1 ", 0) != 0 || sep == std::string::npos) return r;
  r.status = std::atoi(all.c_str() + 9);
  r.headers = all.substr(0, sep);
  r.body = all.substr(sep + 4);
  return r;
}

std::string header(const Response& r, const std::string& name) {
  std::size_t p = r.headers.find("\r\n" + name + ": ");
  if (p == std::string::npos) return "";
  p += name.size() + 4;
  return r.headers.substr(p, r.headers.find("\r\n", p) - p);
}

// ------------------------------------------------------------------ scene

Grid cube(int n) {
  Grid g;
  g.size = {n, n, n};
  g.spacing = Vec3::Constant(1.0);
  g.origin = Vec3::Constant(-(n - 1) / 2.0);
  return g;
}

// A 48^3 CT: air with a soft-tissue ball (r 20 mm, 60 HU) holding a bright shell-less
// ball (r 13, 700 HU); and an RGB8 texture on the same grid: green stripes inside r 13,
// black outside.
void writeScene(const fs::path& dir, bool withTexture) {
  Grid g = cube(48);
  Volume<std::int16_t> ct(g, -1000);
  Volume<RGB8> tex(g, RGB8{0, 0, 0});
  for (std::size_t q = 0; q < g.voxelCount(); ++q) {
    auto [i, j, k] = g.unlinear(q);
    Vec3 w = g.indexToWorld(i, j, k);
    double r = w.norm();
    if (r < 20) ct[q] = 60;
    if (r < 13) {
      ct[q] = 700;
      bool stripe = static_cast<int>(std::floor(w[2] / 3.0)) % 2 == 0;
      tex[q] = stripe ? RGB8{30, 220, 40} : RGB8{10, 150, 20};
    }
  }
  writeImage(dir / "ct.nii.gz", ct);
  if (withTexture) writeImage(dir / "texture.nii.gz", tex);
}

struct PixelCounts {
  long green = 0, gray = 0;
};
PixelCounts countPixels(const Image2D& im) {
  PixelCounts c;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      int r = im.at(x, y, 0), g = im.at(x, y, 1), b = im.at(x, y, 2);
      if (g > r + 50 && g > b + 50) ++c.green;
      if (std::abs(r - g) < 12 && std::abs(g - b) < 12 && r > 60) ++c.gray;
    }
  return c;
}

std::string chromiumPath() {
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (::access(p, X_OK) == 0) return p;
  return "";
}

// Starts a headless screenshot of url into png; returns the browser's pid.
pid_t startScreenshot(const std::string& chromium, const std::string& url, const fs::path& png, const fs::path& work) {
  fs::path profile = work / ("profile-" + png.stem().string());
  fs::create_directories(profile);
  std::vector<std::string> argv{chromium,
                                "--headless",
                                "--no-sandbox",
                                "--disable-gpu",
                                "--use-gl=angle",
                                "--use-angle=swiftshader",
                                "--enable-unsafe-swiftshader",
                                "--disable-background-networking",
                                "--disable-component-update",
                                "--disable-sync",
                                "--no-first-run",
                                "--disable-dev-shm-usage",
                                "--user-data-dir=" + profile.string(),
                                "--window-size=800,600",
                                "--virtual-time-budget=15000",
                                "--screenshot=" + png.string(),
                                url};
  return spawn(argv, work / (png.stem().string() + ".chromium.log"));
}

// ------------------------------------------------------------------ tests

TEST(Viewer, RgbaOverlayIsOpaqueExactlyWhereTheTextureIsNotBlack) {
  Volume<RGB8> t(cube(4), RGB8{0, 0, 0});
  t[0] = {1, 0, 0};
  t[1] = {0, 0, 9};
  t[2] = {200, 100, 50};
  Volume<RGBA8> o = render::rgbaOverlay(t);
  ASSERT_EQ(o.size(), t.size());
  EXPECT_TRUE(sameGrid(o.grid, t.grid));
  EXPECT_EQ(o[0], (RGBA8{1, 0, 0, 255}));
  EXPECT_EQ(o[1], (RGBA8{0, 0, 9, 255}));
  EXPECT_EQ(o[2], (RGBA8{200, 100, 50, 255}));
  for (std::size_t n = 3; n < o.size(); ++n) EXPECT_EQ(o[n], (RGBA8{0, 0, 0, 0}));
}

TEST(Viewer, PageImportsNiivueAndSetsUpRenderModeWithAHiddenClipQuad) {
  render::ViewerPageOptions o;
  o.ctUrl = "../ct.nii.gz";
  o.overlayUrl = "overlay.nii.gz";
  std::string html = render::viewerHtml(o);
  EXPECT_NE(html.find("import { Niivue, SLICE_TYPE } from './niivue.js'"), std::string::npos);
  EXPECT_NE(html.find("\"ct\":\"../ct.nii.gz\""), std::string::npos);
  EXPECT_NE(html.find("\"overlay\":\"overlay.nii.gz\""), std::string::npos);
  EXPECT_NE(html.find("\"window\":[-200.0,1000.0]"), std::string::npos);
  EXPECT_NE(html.find("SLICE_TYPE.RENDER"), std::string::npos);
  EXPECT_NE(html.find("setClipPlaneColor([0, 0, 0, 0])"), std::string::npos);
  EXPECT_NE(html.find("id=\"clipDepth\""), std::string::npos);
  EXPECT_EQ(html.find('@'), std::string::npos) << "a template token was left";

  render::ViewerPageOptions bad = o;
  bad.window = {100, 100};
  EXPECT_THROW(render::viewerHtml(bad), Error);
  bad = o;
  bad.overlayOpacity = 1.5;
  EXPECT_THROW(render::viewerHtml(bad), Error);
  bad = o;
  bad.ctUrl = "x\"><script>";
  EXPECT_THROW(render::viewerHtml(bad), Error);
  bad = o;
  bad.ctUrl.clear();
  bad.overlayUrl.clear();
  EXPECT_THROW(render::viewerHtml(bad), Error);
}

TEST(HttpServer, ContentTypes) {
  EXPECT_EQ(contentTypeFor("index.html"), "text/html; charset=utf-8");
  EXPECT_EQ(contentTypeFor("viewer/niivue.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(contentTypeFor("a/texture.nii.gz"), "application/gzip");
  EXPECT_EQ(contentTypeFor("x.GZ"), "application/gzip");
  EXPECT_EQ(contentTypeFor("report.json"), "application/json");
  EXPECT_EQ(contentTypeFor("ct.nii"), "application/octet-stream");
}

TEST(HttpServer, ServesFilesAndRefusesPathsOutsideTheRoot) {
  fs::path dir = testutil::tempDir("http");
  fs::create_directories(dir / "root" / "viewer");
  std::ofstream(dir / "root" / "viewer" / "index.html") << "<p>hi</p>";
  std::ofstream(dir / "root" / "a b.nii.gz") << "GZDATA";
  std::ofstream(dir / "secret.txt") << "secret";
  fs::create_directories(dir / "root" / ".hidden");
  std::ofstream(dir / "root" / ".hidden" / "x.txt") << "x";
  fs::create_symlink(dir / "secret.txt", dir / "root" / "link.txt");

  HttpServer server(dir / "root", 0);
  ASSERT_GT(server.port(), 0);
  std::thread t([&] { server.serve(); });
  int p = server.port();
  Response r = httpGet(p, "/viewer/index.html?x=1");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "<p>hi</p>");
  EXPECT_EQ(header(r, "Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(header(r, "Content-Length"), "9");
  EXPECT_EQ(httpGet(p, "/viewer/").body, "<p>hi</p>");
  r = httpGet(p, "/a%20b.nii.gz");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "GZDATA");
  EXPECT_EQ(header(r, "Content-Type"), "application/gzip");
  EXPECT_EQ(header(r, "Content-Encoding"), "");
  r = httpGet(p, "/a%20b.nii.gz", "HEAD");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "");
  EXPECT_EQ(httpGet(p, "/../secret.txt").status, 403);
  EXPECT_EQ(httpGet(p, "/viewer/../../secret.txt").status, 403);
  EXPECT_EQ(httpGet(p, "/%2e%2e/secret.txt").status, 403);
  EXPECT_EQ(httpGet(p, "/link.txt").status, 403);
  EXPECT_EQ(httpGet(p, "/.hidden/x.txt").status, 403);
  EXPECT_EQ(httpGet(p, "/missing.js").status, 404);
  EXPECT_EQ(httpGet(p, "/viewer/index.html", "POST").status, 405);
  EXPECT_EQ(httpGet(p, "/%zz").status, 400);
  server.stop();
  t.join();
  EXPECT_EQ(server.requestsServed(), 12);

  EXPECT_THROW(HttpServer(dir / "missing", 0), Error);
  HttpServer first(dir / "root", 0);
  try {
    HttpServer second(dir / "root", first.port());
    ADD_FAILURE() << "a port in use was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--port " + std::to_string(first.port())), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(HttpServer, AnswersAreDecidedFromTheRequestBytesAlone) {
  anatex::fuzz::Harness fuzzRoot("http");  // root/: viewer/index.html, "a b.nii.gz", .hidden/, link.txt -> ../secret.txt
  const fs::path root = fs::canonical(fuzzRoot.dir() / "root");
  auto answer = [&](const std::string& request) { return answerRequest(request, root); };
  HttpAnswer a = answer("GET /viewer/?v=2 HTTP/1.1\r\nHost: localhost\r\n\r\n");
  EXPECT_EQ(a.status, 200);
  EXPECT_EQ(a.file, root / "viewer" / "index.html");
  EXPECT_FALSE(a.head);
  a = answer("HEAD /a%20b.nii.gz HTTP/1.1\r\n\r\nignored body");
  EXPECT_EQ(a.status, 200);
  EXPECT_TRUE(a.head);
  EXPECT_EQ(a.file, root / "a b.nii.gz");
  EXPECT_EQ(answer("GET /viewer/index.html HTTP/1.1").status, 200);  // no blank line yet: the server's 16 KB cap
  EXPECT_EQ(answer("").status, 400);
  EXPECT_EQ(answer("GET /viewer/index.html\r\n\r\n").status, 400);  // no version
  EXPECT_EQ(answer("GET viewer/index.html HTTP/1.1\r\n\r\n").status, 400);
  EXPECT_EQ(answer("GET /a%2 HTTP/1.1\r\n\r\n").status, 400);
  EXPECT_EQ(answer("DELETE /viewer/index.html HTTP/1.1\r\n\r\n").status, 405);
  EXPECT_EQ(answer("GET /link.txt HTTP/1.1\r\n\r\n").status, 403);
  EXPECT_EQ(answer("GET /.hidden/x.txt HTTP/1.1\r\n\r\n").status, 403);
  EXPECT_EQ(answer("GET /viewer/%2e%2e/%2e%2e/secret.txt HTTP/1.1\r\n\r\n").status, 403);
  EXPECT_EQ(answer("GET /a%00b HTTP/1.1\r\n\r\n").status, 403);
  a = answer("GET /missing.js HTTP/1.1\r\n\r\n");
  EXPECT_EQ(a.status, 404);
  EXPECT_TRUE(a.file.empty());
}

TEST(ViewCli, BadInputsGiveOneLineErrorsAndNoFiles) {
  fs::path dir = testutil::tempDir("view-bad");
  fs::create_directories(dir / "empty");
  CliRun r = runCli({"view", (dir / "missing").string(), "--no-serve"}, dir / "a.log");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.log.find("anatex: error: view " + (dir / "missing").string() + ": no such folder"), std::string::npos)
      << r.log;
  r = runCli({"view", (dir / "empty").string(), "--no-serve"}, dir / "b.log");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.log.find("no ct.nii.gz or texture.nii.gz"), std::string::npos) << r.log;
  r = runCli({"view", (dir / "empty").string(), "--no-serve", "--ct", (dir / "nope.nii.gz").string()}, dir / "c.log");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.log.find("--ct " + (dir / "nope.nii.gz").string() + ": no such file"), std::string::npos) << r.log;
  // niivue missing (as after an npm install without network): one clear line.
  writeScene(dir / "empty", true);
  r = runCli({"view", (dir / "empty").string(), "--no-serve"}, dir / "d.log", {"ANATEX_NIIVUE=/nonexistent/index.js"});
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.log.find("anatex: error: ANATEX_NIIVUE=/nonexistent/index.js: no niivue module"), std::string::npos)
      << r.log;
  EXPECT_EQ(std::count(r.log.begin(), r.log.end(), '\n'), 1) << r.log;
  EXPECT_FALSE(fs::exists(dir / "empty" / "viewer"));
  fs::remove_all(dir);
}

TEST(ViewCli, WritesThePageTheModuleAndAnRgbaOverlay) {
  fs::path dir = testutil::tempDir("view-page");
  writeScene(dir, true);
  CliRun r = runCli({"view", dir.string(), "--no-serve", "--mha"}, dir.parent_path() / (dir.filename().string() + ".log"));
  if (r.rc != 0 && r.log.find("niivue is not installed") != std::string::npos)
    GTEST_SKIP() << "niivue is not installed (the build's npm step needs network): " << r.log;
  ASSERT_EQ(r.rc, 0) << r.log;
  EXPECT_TRUE(fs::exists(dir / "viewer" / "index.html"));
  EXPECT_GT(fs::file_size(dir / "viewer" / "niivue.js"), 100000u);
  std::string html = readText(dir / "viewer" / "index.html");
  EXPECT_NE(html.find("\"ct\":\"../ct.nii.gz\""), std::string::npos);
  EXPECT_NE(html.find("\"overlay\":\"overlay.nii.gz\""), std::string::npos);
  ImageInfo info = readImageInfo(dir / "viewer" / "overlay.nii.gz");
  EXPECT_EQ(info.components, 4);
  auto rgba = readImage<RGBA8>(dir / "viewer" / "overlay.nii.gz");
  auto rgb = readImage<RGB8>(dir / "texture.nii.gz");
  ASSERT_TRUE(sameGrid(rgba.grid, rgb.grid));
  long opaque = 0;
  for (std::size_t n = 0; n < rgb.size(); ++n) {
    bool inside = rgb[n] != RGB8{0, 0, 0};
    ASSERT_EQ(rgba[n][3], inside ? 255 : 0);
    opaque += inside;
  }
  EXPECT_GT(opaque, 5000);
  // --mha: the same volumes as MetaImage for ParaView, geometry kept.
  EXPECT_EQ(readImageInfo(dir / "viewer" / "overlay.mha").components, 4);
  EXPECT_TRUE(sameGrid(readImageInfo(dir / "viewer" / "ct.mha").grid, rgb.grid));
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_NE(e.path().filename().string().rfind(".anatex-staging", 0), 0u) << "staging folder left";
  fs::remove_all(dir);
}

TEST(ViewBrowser, HeadlessChromiumShowsTheTexturedOverlayAndTheControlDoesNot) {
  std::string chromium = chromiumPath();
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed (scripts/install-deps.sh installs it)";
  fs::path work = testutil::tempDir("view-browser");
  fs::path withTex = work / "textured", control = work / "control";
  fs::create_directories(withTex);
  fs::create_directories(control);
  writeScene(withTex, true);
  writeScene(control, false);
  for (const fs::path& d : {withTex, control}) {
    CliRun r = runCli({"view", d.string(), "--no-serve", "--quiet"}, work / (d.filename().string() + ".view.log"));
    if (r.rc != 0 && r.log.find("niivue is not installed") != std::string::npos)
      GTEST_SKIP() << "niivue is not installed (the build's npm step needs network): " << r.log;
    ASSERT_EQ(r.rc, 0) << r.log;
  }
  ServerProcess s1(withTex, work / "serve1.log"), s2(control, work / "serve2.log");
  ASSERT_FALSE(s1.url.empty()) << readText(work / "serve1.log");
  ASSERT_FALSE(s2.url.empty()) << readText(work / "serve2.log");
  // Both screenshots at once (each is mostly SwiftShader on one core), 40 s at most.
  auto t0 = std::chrono::steady_clock::now();
  pid_t b1 = startScreenshot(chromium, s1.url + "?ui=0", work / "textured.png", work);
  pid_t b2 = startScreenshot(chromium, s2.url + "?ui=0", work / "control.png", work);
  int rc1 = waitFor(b1, 40);
  double left = 40 - std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  int rc2 = waitFor(b2, std::max(left, 1.0));
  EXPECT_EQ(s1.stop(), 0) << "the server did not stop cleanly on SIGTERM";
  EXPECT_EQ(s2.stop(), 0);
  ASSERT_EQ(rc1, 0) << readText(work / "textured.chromium.log");
  ASSERT_EQ(rc2, 0) << readText(work / "control.chromium.log");
  Image2D a = readImage2D(work / "textured.png", 3), b = readImage2D(work / "control.png", 3);
  ASSERT_EQ(a.width, 800);
  ASSERT_EQ(a.height, 600);
  PixelCounts ca = countPixels(a), cb = countPixels(b);
  std::printf("[ viewer   ] textured: %ld green, %ld gray px; control: %ld green, %ld gray px (%s)\n", ca.green,
              ca.gray, cb.green, cb.gray, work.c_str());
  EXPECT_GT(ca.green, 2000) << "the textured overlay is not drawn: " << (work / "textured.png");
  EXPECT_GT(cb.gray, 2000) << "the control page drew no CT: " << (work / "control.png");
  EXPECT_LT(cb.green, 50) << "the control (no overlay) shows texture colour: " << (work / "control.png");
  if (!::testing::Test::HasFailure() && !std::getenv("ANATEX_KEEP_VIEW_TEST")) fs::remove_all(work);
}

}  // namespace
