// Pablo's .m3d registry files (contract in include/anatex/medial/mrep_io.h, parseM3d;
// format in docs/formats.md): both atom dialects and the model-level transformation. All
// geometry ends up in world LPS millimetres.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <numbers>
#include <string>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "anatex/core/error.h"
#include "anatex/medial/mrep_io.h"
#include "mrep_io_detail.h"

namespace anatex {

using detail::checkRadius;
using detail::checkUnit;

namespace {

// ------------------------------------------------------------------ .m3d registry tree

struct RegNode {
  std::map<std::string, std::pair<std::string, int>> leaves;  // name -> (value, line)
  std::map<std::string, std::unique_ptr<RegNode>> blocks;
  int line = 0;
};

class RegParser {
 public:
  RegParser(const std::string& text, const std::string& src) : t_(text), src_(src) {}

  std::unique_ptr<RegNode> parse() {
    auto root = std::make_unique<RegNode>();
    parseItems(*root, "", true);
    return root;
  }

 private:
  const std::string& t_;
  const std::string& src_;
  std::size_t p_ = 0;
  int line_ = 1;

  void skipSpaceAndComments() {
    while (p_ < t_.size()) {
      const char c = t_[p_];
      if (c == '\n') {
        ++line_;
        ++p_;
      } else if (std::isspace(static_cast<unsigned char>(c))) {
        ++p_;
      } else if (c == '#' || (c == '/' && p_ + 1 < t_.size() && t_[p_ + 1] == '/')) {
        while (p_ < t_.size() && t_[p_] != '\n') ++p_;
      } else {
        break;
      }
    }
  }

  // Items until '}' (or end of text at top level).
  void parseItems(RegNode& node, const std::string& path, bool top) {
    for (;;) {
      skipSpaceAndComments();
      if (p_ >= t_.size()) {
        if (top) return;
        fail("{}: line {}: unexpected end of file inside block '{}' (missing '}}')", src_, line_, path);
      }
      if (t_[p_] == '}') {
        if (top) fail("{}: line {}: unmatched '}}'", src_, line_);
        ++p_;
        return;
      }
      // A key: everything up to '{' or '=' (whitespace removed, so "ux [0]" reads as "ux[0]").
      const int keyLine = line_;
      std::string key;
      while (p_ < t_.size() && t_[p_] != '{' && t_[p_] != '=' && t_[p_] != ';' && t_[p_] != '}') {
        if (t_[p_] == '\n') ++line_;
        if (!std::isspace(static_cast<unsigned char>(t_[p_]))) key += t_[p_];
        ++p_;
      }
      if (p_ >= t_.size())
        fail("{}: line {}: unexpected end of file after '{}'", src_, keyLine, key);
      if (key.empty()) fail("{}: line {}: expected a key before '{}'", src_, line_, t_[p_]);
      const std::string full = path.empty() ? key : path + "." + key;
      if (t_[p_] == '{') {
        ++p_;
        if (node.blocks.count(key) || node.leaves.count(key))
          fail("{}: line {}: duplicate key '{}'", src_, keyLine, full);
        auto child = std::make_unique<RegNode>();
        child->line = keyLine;
        parseItems(*child, full, false);
        node.blocks.emplace(key, std::move(child));
      } else if (t_[p_] == '=') {
        ++p_;
        std::string value;
        bool quoted = false;
        skipInlineSpace();
        if (p_ < t_.size() && t_[p_] == '"') {
          quoted = true;
          ++p_;
          while (p_ < t_.size() && t_[p_] != '"') {
            if (t_[p_] == '\n') ++line_;
            value += t_[p_++];
          }
          if (p_ >= t_.size()) fail("{}: line {}: unterminated string for '{}'", src_, keyLine, full);
          ++p_;
        }
        while (p_ < t_.size() && t_[p_] != ';' && t_[p_] != '}' && t_[p_] != '{') {
          if (t_[p_] == '\n') ++line_;
          if (!quoted) value += t_[p_];
          ++p_;
        }
        if (p_ >= t_.size())
          fail("{}: line {}: unexpected end of file in the value of '{}' (truncated?)", src_, keyLine, full);
        if (t_[p_] != ';') fail("{}: line {}: '{}': expected ';' after the value", src_, keyLine, full);
        ++p_;
        if (!quoted) {
          while (!value.empty() && std::isspace(static_cast<unsigned char>(value.back()))) value.pop_back();
        }
        if (node.blocks.count(key) || node.leaves.count(key))
          fail("{}: line {}: duplicate key '{}'", src_, keyLine, full);
        node.leaves.emplace(key, std::make_pair(value, keyLine));
      } else {
        fail("{}: line {}: '{}': expected '=' or '{{'", src_, keyLine, full);
      }
    }
  }

  void skipInlineSpace() {
    while (p_ < t_.size() && t_[p_] != '\n' && std::isspace(static_cast<unsigned char>(t_[p_]))) ++p_;
  }
};

// Typed access to a registry block; `where` prefixes error messages ("primitive[1][3]").
class Reg {
 public:
  Reg(const RegNode& n, std::string where, const std::string& src) : n_(n), where_(std::move(where)), src_(src) {}

  bool has(const std::string& k) const { return n_.leaves.count(k) > 0; }
  bool hasBlock(const std::string& k) const { return n_.blocks.count(k) > 0; }
  const RegNode* block(const std::string& k) const {
    auto it = n_.blocks.find(k);
    return it == n_.blocks.end() ? nullptr : it->second.get();
  }
  const RegNode& node() const { return n_; }

  std::string str(const std::string& k) const {
    auto it = n_.leaves.find(k);
    if (it == n_.leaves.end()) fail("{}: {}: missing {}", src_, where_, k);
    return it->second.first;
  }
  double num(const std::string& k) const {
    auto it = n_.leaves.find(k);
    if (it == n_.leaves.end()) fail("{}: {}: missing {}", src_, where_, k);
    return parseNumber(it->second.first, k, it->second.second);
  }
  double num(const std::string& k, double dflt) const { return has(k) ? num(k) : dflt; }
  int integer(const std::string& k) const {
    const double v = num(k);
    if (v != std::floor(v) || v < 0 || v > 1e6)
      fail("{}: {}: {} = {} is not a non-negative integer", src_, where_, k, str(k));
    return static_cast<int>(v);
  }
  const std::string& where() const { return where_; }

 private:
  const RegNode& n_;
  std::string where_;
  const std::string& src_;

  double parseNumber(const std::string& s, const std::string& k, int line) const {
    double v = 0;
    const char* b = s.data();
    const char* e = s.data() + s.size();
    if (!s.empty() && *b == '+') ++b;
    auto [ptr, ec] = std::from_chars(b, e, v);
    if (s.empty() || ec != std::errc() || ptr != e || !std::isfinite(v))
      fail("{}: {}: {} = '{}' is not a number (line {})", src_, where_, k, s, line);
    return v;
  }
};

struct M3dTransform {
  double scale = 1.0;
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Vec3 translation = Vec3::Zero();
};

Eigen::Quaterniond readQuaternion(const Reg& r, const std::string& src, const char* w, const char* x, const char* y,
                                  const char* z) {
  Eigen::Quaterniond q(r.num(w), r.num(x), r.num(y), r.num(z));
  const double n = q.norm();
  if (!(n > 1e-12)) fail("{}: {}: zero quaternion ({} {} {} {})", src, r.where(), w, x, y, z);
  q.coeffs() /= n;
  return q;
}

}  // namespace

// ==================================================================== .m3d

MRep parseM3d(const std::string& text, const std::string& src) {
  const std::unique_ptr<RegNode> root = RegParser(text, src).parse();
  auto mit = root->blocks.find("model");
  if (mit == root->blocks.end()) fail("{}: no 'model {{ ... }}' block (not a Pablo .m3d file?)", src);
  const Reg model(*mit->second, "model", src);

  int figureCount = 1;
  if (model.has("figureCount")) figureCount = model.integer("figureCount");
  if (figureCount != 1)
    fail("{}: model.figureCount: {} figures; only single-figure m-reps are supported", src, figureCount);
  if (model.hasBlock("figure[1]"))
    fail("{}: model.figure[1]: a second figure is present; only single-figure m-reps are supported", src);
  const RegNode* fig = model.block("figure[0]");
  if (!fig) fail("{}: model: missing figure[0]", src);
  const Reg figure(*fig, "figure[0]", src);
  if (figure.has("type") && figure.str("type") != "QuadFigure")
    fail("{}: figure[0].type: '{}' is not supported (QuadFigure only)", src, figure.str("type"));

  MRep m;
  m.topology = GridTopology::Quad;
  m.rows = figure.integer("numRows");
  m.cols = figure.integer("numColumns");
  if (m.rows < 2 || m.cols < 2) fail("{}: figure[0]: grid {} x {}; need at least 2 x 2", src, m.rows, m.cols);
  m.name = model.has("name") ? model.str("name") : std::string();
  if (figure.has("name") && !figure.str("name").empty()) m.name = figure.str("name");
  m.atoms.assign(static_cast<std::size_t>(m.rows) * m.cols, MedialAtom{});

  // Primitive blocks outside the declared grid are an inconsistency, not an unknown key.
  for (const auto& [key, node] : fig->blocks) {
    int i = -1, j = -1;
    if (std::sscanf(key.c_str(), "primitive[%d][%d]", &i, &j) == 2 && (i < 0 || j < 0 || i >= m.rows || j >= m.cols))
      fail("{}: figure[0].{}: outside the {} x {} grid (numRows x numColumns)", src, key, m.rows, m.cols);
  }

  for (int i = 0; i < m.rows; ++i) {
    for (int j = 0; j < m.cols; ++j) {
      const std::string name = fmt::format("primitive[{}][{}]", i, j);
      const RegNode* pn = figure.block(name);
      if (!pn) fail("{}: figure[0]: missing {}", src, name);
      const Reg p(*pn, name, src);
      const bool border = m.isCrestAtom(i, j);
      bool end = border;
      if (p.has("type")) {
        const std::string type = p.str("type");
        if (type == "EndPrimitive") end = true;
        else if (type == "StandardPrimitive") end = false;
        else fail("{}: {}: type '{}' must be EndPrimitive or StandardPrimitive", src, name, type);
      }
      if (border && !end)
        fail("{}: {}: border atom is a StandardPrimitive (every border atom of a quad figure needs a crest spoke)",
             src, name);
      MedialAtom& a = m.atom(i, j);
      a.x = Vec3(p.num("x"), p.num("y"), p.num("z"));
      // An EndPrimitive inside the grid keeps no crest spoke: only border atoms have one in MRep.
      const bool readCrest = border;
      if (p.has("qx")) {
        // Lie dialect: frame quaternion, common radius, half-angle theta (degrees), elongation.
        const Eigen::Quaterniond q = readQuaternion(p, src, "qw", "qx", "qy", "qz");
        const double r = p.num("r");
        checkRadius(r, src, name);
        const double th = p.num("theta") * std::numbers::pi / 180.0;
        a.spokes[0] = {q * Vec3(std::cos(th), -std::sin(th), 0.0), r};
        a.spokes[1] = {q * Vec3(std::cos(th), std::sin(th), 0.0), r};
        if (readCrest) {
          const double eta = p.num("elongation");
          if (!(eta > 0.0)) fail("{}: {}: elongation = {:.6g} must be > 0", src, name, eta);
          a.crest = Spoke{q * Vec3::UnitX(), eta * r};
        }
      } else {
        // Spoke dialect: ux[k] uy[k] uz[k] r[k], k = 0, 1 and 2 (crest).
        auto spoke = [&](int k) {
          const Vec3 U(p.num(fmt::format("ux[{}]", k)), p.num(fmt::format("uy[{}]", k)),
                       p.num(fmt::format("uz[{}]", k)));
          const std::string rk = fmt::format("r[{}]", k);
          const double r = p.num(rk);
          checkUnit(U, src, fmt::format("{}: ux[{}] uy[{}] uz[{}]", name, k, k, k));
          checkRadius(r, src, fmt::format("{}: {}", name, rk));
          return Spoke{U, r};
        };
        a.spokes[0] = spoke(0);
        a.spokes[1] = spoke(1);
        if (readCrest) a.crest = spoke(2);
      }
    }
  }

  // The model-level similarity transformation: world = scale * R * p + translation.
  M3dTransform tf;
  if (const RegNode* tn = model.block("transformation")) {
    const Reg t(*tn, "transformation", src);
    tf.scale = t.num("scale", 1.0);
    if (!(tf.scale > 0.0)) fail("{}: transformation.scale: {:.6g} must be > 0", src, tf.scale);
    if (const RegNode* rn = t.block("rotation")) tf.rotation = readQuaternion(Reg(*rn, "transformation.rotation", src), src, "w", "x", "y", "z");
    if (const RegNode* tr = t.block("translation")) {
      const Reg tt(*tr, "transformation.translation", src);
      tf.translation = Vec3(tt.num("x", 0.0), tt.num("y", 0.0), tt.num("z", 0.0));
    }
  }
  const Mat3 R = tf.rotation.toRotationMatrix();
  for (MedialAtom& a : m.atoms) {
    a.x = tf.scale * (R * a.x) + tf.translation;
    for (Spoke& s : a.spokes) {
      s.U = (R * s.U).normalized();
      s.r *= tf.scale;
    }
    if (a.crest) {
      a.crest->U = (R * a.crest->U).normalized();
      a.crest->r *= tf.scale;
    }
  }
  m.validate(src);
  return m;
}

}  // namespace anatex
