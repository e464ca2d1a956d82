#include "data/osim.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <pugixml.hpp>
#include <sstream>

#include "data/io.h"

namespace mocap {
namespace {

constexpr int kMaxItems = 10000;

// Natural spline: second derivatives M solve the tridiagonal system with M_0 = M_n-1 = 0.
void PrepareNatural(OsimFunction* f) {
  const size_t n = f->x.size();
  const auto& x = f->x;
  const auto& y = f->y;
  f->b.assign(n, 0.0);
  f->c.assign(n, 0.0);
  f->d.assign(n, 0.0);
  if (n < 2) return;
  std::vector<double> m(n, 0.0);
  if (n > 2) {
    // Thomas algorithm on rows 1..n-2.
    std::vector<double> diag(n, 0.0), rhs(n, 0.0), upper(n, 0.0);
    for (size_t i = 1; i + 1 < n; ++i) {
      const double h0 = x[i] - x[i - 1], h1 = x[i + 1] - x[i];
      diag[i] = 2.0 * (h0 + h1);
      upper[i] = h1;
      rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
      if (i > 1) {
        const double w = h0 / diag[i - 1];
        diag[i] -= w * upper[i - 1];
        rhs[i] -= w * rhs[i - 1];
      }
    }
    for (size_t i = n - 2; i >= 1; --i) {
      m[i] = (rhs[i] - (i + 2 < n ? upper[i] * m[i + 1] : 0.0)) / diag[i];
      if (i == 1) break;
    }
  }
  for (size_t i = 0; i + 1 < n; ++i) {
    const double h = x[i + 1] - x[i];
    f->b[i] = (y[i + 1] - y[i]) / h - h * (2.0 * m[i] + m[i + 1]) / 6.0;
    f->c[i] = m[i] / 2.0;
    f->d[i] = (m[i + 1] - m[i]) / (6.0 * h);
  }
  // Slope at the last knot, for extrapolation.
  const double h = x[n - 1] - x[n - 2];
  f->b[n - 1] = f->b[n - 2] + 2.0 * f->c[n - 2] * h + 3.0 * f->d[n - 2] * h * h;
}

// Forsythe, Malcolm & Moler (1977) "spline": end conditions match the third
// derivative of the cubic through the first (last) four points; SIMM's and
// OpenSim's SimmSpline. With three points the ends get zero third derivative.
void PrepareFmm(OsimFunction* f) {
  const int n = static_cast<int>(f->x.size());
  const auto& x = f->x;
  const auto& y = f->y;
  auto& b = f->b;
  auto& c = f->c;
  auto& d = f->d;
  b.assign(n, 0.0);
  c.assign(n, 0.0);
  d.assign(n, 0.0);
  if (n < 2) return;
  if (n < 3) {
    b[0] = b[1] = (y[1] - y[0]) / (x[1] - x[0]);
    return;
  }
  d[0] = x[1] - x[0];
  c[1] = (y[1] - y[0]) / d[0];
  for (int i = 1; i < n - 1; ++i) {
    d[i] = x[i + 1] - x[i];
    b[i] = 2.0 * (d[i - 1] + d[i]);
    c[i + 1] = (y[i + 1] - y[i]) / d[i];
    c[i] = c[i + 1] - c[i];
  }
  b[0] = -d[0];
  b[n - 1] = -d[n - 2];
  c[0] = 0.0;
  c[n - 1] = 0.0;
  if (n > 3) {
    c[0] = c[2] / (x[3] - x[1]) - c[1] / (x[2] - x[0]);
    c[n - 1] = c[n - 2] / (x[n - 1] - x[n - 3]) - c[n - 3] / (x[n - 2] - x[n - 4]);
    c[0] = c[0] * d[0] * d[0] / (x[3] - x[0]);
    c[n - 1] = -c[n - 1] * d[n - 2] * d[n - 2] / (x[n - 1] - x[n - 4]);
  }
  for (int i = 1; i < n; ++i) {
    const double t = d[i - 1] / b[i - 1];
    b[i] -= t * d[i - 1];
    c[i] -= t * c[i - 1];
  }
  c[n - 1] /= b[n - 1];
  for (int i = n - 2; i >= 0; --i) c[i] = (c[i] - d[i] * c[i + 1]) / b[i];
  b[n - 1] = (y[n - 1] - y[n - 2]) / d[n - 2] + d[n - 2] * (c[n - 2] + 2.0 * c[n - 1]);
  for (int i = 0; i < n - 1; ++i) {
    b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i]);
    d[i] = (c[i + 1] - c[i]) / d[i];
    c[i] *= 3.0;
  }
  c[n - 1] *= 3.0;
  d[n - 1] = d[n - 2];
}

// Interval k with x[k] <= v < x[k+1] (clamped to [0, n-2]).
size_t SplineInterval(const std::vector<double>& x, double v) {
  const auto it = std::upper_bound(x.begin(), x.end(), v);
  size_t k = it == x.begin() ? 0 : static_cast<size_t>(it - x.begin()) - 1;
  return std::min(k, x.size() - 2);
}

}  // namespace

void OsimFunction::Prepare() {
  if (type == OsimFunctionType::kSimmSpline) PrepareFmm(this);
  if (type == OsimFunctionType::kNaturalSpline) PrepareNatural(this);
  for (auto& f : inner) f.Prepare();
}

double OsimFunction::Value(double v) const {
  switch (type) {
    case OsimFunctionType::kConstant:
      return value;
    case OsimFunctionType::kLinear:
      return coefficients[0] * v + coefficients[1];
    case OsimFunctionType::kPolynomial: {
      double r = 0.0;
      for (double a : coefficients) r = r * v + a;
      return r;
    }
    case OsimFunctionType::kSimmSpline:
    case OsimFunctionType::kNaturalSpline: {
      if (x.size() == 1) return y[0];
      if (v < x.front()) return y.front() + (v - x.front()) * b.front();
      if (v > x.back()) return y.back() + (v - x.back()) * b.back();
      const size_t k = SplineInterval(x, v);
      const double dx = v - x[k];
      return y[k] + dx * (b[k] + dx * (c[k] + dx * d[k]));
    }
    case OsimFunctionType::kMultiplier:
      return scale * inner[0].Value(v);
  }
  return 0.0;
}

double OsimFunction::Derivative(double v) const {
  switch (type) {
    case OsimFunctionType::kConstant:
      return 0.0;
    case OsimFunctionType::kLinear:
      return coefficients[0];
    case OsimFunctionType::kPolynomial: {
      double r = 0.0;
      const size_t n = coefficients.size();
      for (size_t i = 0; i + 1 < n; ++i) r = r * v + coefficients[i] * static_cast<double>(n - 1 - i);
      return r;
    }
    case OsimFunctionType::kSimmSpline:
    case OsimFunctionType::kNaturalSpline: {
      if (x.size() == 1) return 0.0;
      if (v < x.front()) return b.front();
      if (v > x.back()) return b.back();
      const size_t k = SplineInterval(x, v);
      const double dx = v - x[k];
      return b[k] + dx * (2.0 * c[k] + 3.0 * dx * d[k]);
    }
    case OsimFunctionType::kMultiplier:
      return scale * inner[0].Derivative(v);
  }
  return 0.0;
}

OsimFunction MakeSimmSpline(std::vector<double> x, std::vector<double> y) {
  OsimFunction f;
  f.type = OsimFunctionType::kSimmSpline;
  f.x = std::move(x);
  f.y = std::move(y);
  f.Prepare();
  return f;
}

OsimFunction MakeNaturalSpline(std::vector<double> x, std::vector<double> y) {
  OsimFunction f;
  f.type = OsimFunctionType::kNaturalSpline;
  f.x = std::move(x);
  f.y = std::move(y);
  f.Prepare();
  return f;
}

int OsimModel::FindCoordinate(const std::string& n) const {
  for (size_t i = 0; i < coordinates.size(); ++i)
    if (coordinates[i].name == n) return static_cast<int>(i);
  return -1;
}
int OsimModel::FindMarker(const std::string& n) const {
  for (size_t i = 0; i < markers.size(); ++i)
    if (markers[i].name == n) return static_cast<int>(i);
  return -1;
}
int OsimModel::FindBody(const std::string& n) const {
  for (size_t i = 0; i < bodies.size(); ++i)
    if (bodies[i] == n) return static_cast<int>(i);
  return -1;
}
std::vector<double> OsimModel::DefaultValues() const {
  std::vector<double> q;
  q.reserve(coordinates.size());
  for (const auto& c : coordinates) q.push_back(c.default_value);
  return q;
}

std::vector<Eigen::Isometry3d> OsimBodyPoses(const OsimModel& model, const std::vector<double>& q) {
  assert(q.size() == model.coordinates.size());
  std::vector<Eigen::Isometry3d> pose(model.bodies.size(), Eigen::Isometry3d::Identity());
  for (const OsimJoint& j : model.joints) {
    const Eigen::Isometry3d ground_from_parent_body =
        j.parent.body < 0 ? Eigen::Isometry3d::Identity() : pose[j.parent.body];
    Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    for (int i = 0; i < 6; ++i) {
      const OsimTransformAxis& a = j.axes[i];
      const double v = a.function.Value(a.coordinate >= 0 ? q[a.coordinate] : 0.0);
      if (i < 3) {
        r = r * Eigen::AngleAxisd(v, a.axis).toRotationMatrix();
      } else {
        t += v * a.axis;
      }
    }
    Eigen::Isometry3d p_from_m = Eigen::Isometry3d::Identity();
    p_from_m.linear() = r;
    p_from_m.translation() = t;
    pose[j.child_body] =
        ground_from_parent_body * j.parent.body_from_frame * p_from_m * j.child.body_from_frame.inverse();
  }
  return pose;
}

std::vector<Eigen::Vector3d> OsimMarkerPositions(const OsimModel& model, const std::vector<double>& q) {
  const std::vector<Eigen::Isometry3d> pose = OsimBodyPoses(model, q);
  std::vector<Eigen::Vector3d> out;
  out.reserve(model.markers.size());
  for (const auto& m : model.markers) out.push_back(m.body < 0 ? m.location : pose[m.body] * m.location);
  return out;
}

// ----------------------------------------------------------------- reading

namespace {

std::string Trimmed(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

std::string Where(const pugi::xml_node& node) {
  std::string s = node.name();
  const char* n = node.attribute("name").value();
  if (n && *n) s += std::string(" '") + n + "'";
  return s;
}

// A double as OpenSim writes it: a decimal number, or Inf / Infinity / NaN in
// any case with an optional sign (SimTK writes "Inf" and "-Inf"; 3.x files
// often hold "Infinity"). False when the token is not a number.
bool ParseOpenSimDouble(const std::string& token, double* v) {
  std::string t = token;
  double sign = 1.0;
  if (!t.empty() && (t[0] == '+' || t[0] == '-')) {
    sign = t[0] == '-' ? -1.0 : 1.0;
    t = t.substr(1);
  }
  std::string lower;
  for (char ch : t) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (lower == "inf" || lower == "infinity") {
    *v = sign * std::numeric_limits<double>::infinity();
    return true;
  }
  if (lower == "nan") {
    *v = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  // Digits only from here (strtod would also take hex floats and "infinity" spellings).
  if (t.empty() || !(std::isdigit(static_cast<unsigned char>(t[0])) || t[0] == '.')) return false;
  char* end = nullptr;
  *v = sign * std::strtod(t.c_str(), &end);
  return end != t.c_str() && *end == '\0';
}

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}
  Status Error(const pugi::xml_node& node, const std::string& cause) const {
    return FileError(file_, Where(node), cause);
  }
  // OpenSim writes infinity as Inf / Infinity (either sign, any case); only
  // bounds and weights may be infinite (kAllowed), everything else is refused.
  enum class Infinite { kRefused, kAllowed };
  Status Numbers(const pugi::xml_node& node, const char* child, std::vector<double>* out, int expected = -1,
                 Infinite infinite = Infinite::kRefused) const {
    out->clear();
    const pugi::xml_node c = node.child(child);
    if (!c) return Error(node, std::string("missing <") + child + ">");
    std::istringstream in(c.text().get());
    std::string token;
    while (in >> token) {
      double v = 0.0;
      if (!ParseOpenSimDouble(token, &v))
        return Error(node, std::string("<") + child + "> holds '" + token + "', not a number");
      if (std::isnan(v)) return Error(node, std::string("<") + child + "> holds a non-finite number (NaN)");
      if (std::isinf(v) && infinite == Infinite::kRefused)
        return Error(node, std::string("<") + child + "> holds an infinite number where a finite one is needed");
      out->push_back(v);
    }
    if (expected >= 0 && static_cast<int>(out->size()) != expected)
      return Error(node, std::string("<") + child + "> needs " + std::to_string(expected) + " numbers, has " +
                             std::to_string(out->size()));
    return Status::Ok();
  }
  Status Number(const pugi::xml_node& node, const char* child, double* out, bool required,
                Infinite infinite = Infinite::kRefused) const {
    if (!node.child(child)) {
      if (required) return Error(node, std::string("missing <") + child + ">");
      return Status::Ok();
    }
    std::vector<double> v;
    MOCAP_RETURN_IF_ERROR(Numbers(node, child, &v, 1, infinite));
    *out = v[0];
    return Status::Ok();
  }
  Status Bool(const pugi::xml_node& node, const char* child, bool* out) const {
    if (!node.child(child)) return Status::Ok();
    const std::string t = Trimmed(node.child(child).text().get());
    if (t == "true" || t == "1")
      *out = true;
    else if (t == "false" || t == "0")
      *out = false;
    else
      return Error(node, std::string("<") + child + "> is '" + t + "', not true/false");
    return Status::Ok();
  }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

bool IsFunctionName(const std::string& n) {
  return n == "Constant" || n == "LinearFunction" || n == "PolynomialFunction" || n == "SimmSpline" ||
         n == "NaturalCubicSpline" || n == "MultiplierFunction";
}

// The function element of `owner`: a child of a known function type (v4 writes
// <LinearFunction name="function">), or the single element inside <function>.
Status FindFunction(const Reader& r, const pugi::xml_node& owner, pugi::xml_node* out) {
  for (pugi::xml_node c : owner.children()) {
    if (c.type() != pugi::node_element) continue;
    const std::string n = c.name();
    if (n == "function") {
      pugi::xml_node inner = c.first_child();
      while (inner && inner.type() != pugi::node_element) inner = inner.next_sibling();
      if (!inner) return r.Error(owner, "empty <function>");
      *out = inner;
      return Status::Ok();
    }
    if (IsFunctionName(n) || std::string(c.attribute("name").value()) == "function") {
      *out = c;
      return Status::Ok();
    }
  }
  return r.Error(owner, "no function");
}

Status ReadFunction(const Reader& r, const pugi::xml_node& node, OsimFunction* f, int depth = 0) {
  if (depth > 8) return r.Error(node, "functions nested too deeply");
  const std::string type = node.name();
  std::vector<double> v;
  if (type == "Constant") {
    f->type = OsimFunctionType::kConstant;
    MOCAP_RETURN_IF_ERROR(r.Number(node, "value", &f->value, true));
  } else if (type == "LinearFunction") {
    f->type = OsimFunctionType::kLinear;
    MOCAP_RETURN_IF_ERROR(r.Numbers(node, "coefficients", &f->coefficients, 2));
  } else if (type == "PolynomialFunction") {
    f->type = OsimFunctionType::kPolynomial;
    MOCAP_RETURN_IF_ERROR(r.Numbers(node, "coefficients", &f->coefficients));
    if (f->coefficients.empty()) return r.Error(node, "no coefficients");
  } else if (type == "SimmSpline" || type == "NaturalCubicSpline") {
    f->type = type == "SimmSpline" ? OsimFunctionType::kSimmSpline : OsimFunctionType::kNaturalSpline;
    MOCAP_RETURN_IF_ERROR(r.Numbers(node, "x", &f->x));
    MOCAP_RETURN_IF_ERROR(r.Numbers(node, "y", &f->y));
    if (f->x.empty() || f->x.size() != f->y.size())
      return r.Error(node, "x and y need the same, non-zero count of numbers");
    for (size_t i = 1; i < f->x.size(); ++i)
      if (!(f->x[i] > f->x[i - 1])) return r.Error(node, "x is not strictly increasing");
  } else if (type == "MultiplierFunction") {
    f->type = OsimFunctionType::kMultiplier;
    MOCAP_RETURN_IF_ERROR(r.Number(node, "scale", &f->scale, true));
    pugi::xml_node inner;
    const pugi::xml_node holder = node.child("function");
    if (!holder) return r.Error(node, "missing <function>");
    MOCAP_RETURN_IF_ERROR(FindFunction(r, node, &inner));
    f->inner.resize(1);
    MOCAP_RETURN_IF_ERROR(ReadFunction(r, inner, &f->inner[0], depth + 1));
  } else {
    return r.Error(node, "unsupported function type '" + type + "'");
  }
  return Status::Ok();
}

Eigen::Matrix3d BodyFixedXyz(const Eigen::Vector3d& a) {
  return (Eigen::AngleAxisd(a.x(), Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(a.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(a.z(), Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

struct OffsetFrame {
  pugi::xml_node node;
  std::string parent_path;
  Eigen::Isometry3d parent_from_frame = Eigen::Isometry3d::Identity();
};

// Path components after dropping "..", "." and empty parts: "/bodyset/pelvis" -> {bodyset, pelvis}.
std::vector<std::string> PathParts(const std::string& path) {
  std::vector<std::string> parts;
  std::string cur;
  auto flush = [&] {
    if (!cur.empty() && cur != "." && cur != "..") parts.push_back(cur);
    cur.clear();
  };
  for (char ch : path) {
    if (ch == '/')
      flush();
    else
      cur += ch;
  }
  flush();
  return parts;
}

class ModelReader {
 public:
  ModelReader(const Reader& r, OsimModel* m) : r_(r), m_(m) {}

  Status Read(const pugi::xml_node& model) {
    m_->name = model.attribute("name").value();
    ground_name_ = "ground";
    if (pugi::xml_node g = model.child("Ground"); g && *g.attribute("name").value())
      ground_name_ = g.attribute("name").value();
    for (pugi::xml_node b : model.child("BodySet").child("objects").children()) {
      if (b.type() != pugi::node_element) continue;
      if (std::string(b.name()) != "Body") return r_.Error(b, "unsupported body type");
      const std::string n = b.attribute("name").value();
      if (n.empty()) return r_.Error(b, "body without a name");
      if (m_->FindBody(n) >= 0 || n == ground_name_) return r_.Error(b, "body named twice");
      if (m_->bodies.size() >= kMaxItems) return r_.Error(b, "too many bodies");
      m_->bodies.push_back(n);
    }
    // Joints, their coordinates and their offset frames.
    std::vector<pugi::xml_node> joint_nodes;
    for (pugi::xml_node j : model.child("JointSet").child("objects").children())
      if (j.type() == pugi::node_element) joint_nodes.push_back(j);
    for (const auto& j : joint_nodes) {
      for (pugi::xml_node f : j.child("frames").children()) {
        if (f.type() != pugi::node_element) continue;
        if (std::string(f.name()) != "PhysicalOffsetFrame") return r_.Error(f, "unsupported frame type");
        OffsetFrame of;
        MOCAP_RETURN_IF_ERROR(ReadOffset(f, &of));
        joint_frames_[std::string(j.attribute("name").value()) + "/" + f.attribute("name").value()] = of;
      }
    }
    std::vector<OsimJoint> joints;
    for (const auto& j : joint_nodes) {
      OsimJoint joint;
      MOCAP_RETURN_IF_ERROR(ReadJoint(j, &joint));
      joints.push_back(std::move(joint));
    }
    MOCAP_RETURN_IF_ERROR(SortJoints(model, &joints));
    m_->joints = std::move(joints);
    for (pugi::xml_node c : model.child("ConstraintSet").child("objects").children())
      if (c.type() == pugi::node_element) MOCAP_RETURN_IF_ERROR(ReadConstraint(c));
    for (pugi::xml_node mk : model.child("MarkerSet").child("objects").children()) {
      if (mk.type() != pugi::node_element) continue;
      if (std::string(mk.name()) != "Marker") return r_.Error(mk, "unsupported marker type");
      OsimMarker marker;
      marker.name = mk.attribute("name").value();
      if (marker.name.empty()) return r_.Error(mk, "marker without a name");
      if (m_->FindMarker(marker.name) >= 0) return r_.Error(mk, "marker named twice");
      if (m_->markers.size() >= kMaxItems) return r_.Error(mk, "too many markers");
      std::vector<double> loc;
      MOCAP_RETURN_IF_ERROR(r_.Numbers(mk, "location", &loc, 3));
      OsimFrame frame;
      MOCAP_RETURN_IF_ERROR(ResolveFrame(mk, mk.child("socket_parent_frame").text().get(), "", &frame));
      marker.body = frame.body;
      marker.location = frame.body_from_frame * Eigen::Vector3d(loc[0], loc[1], loc[2]);
      m_->markers.push_back(marker);
    }
    return Status::Ok();
  }

 private:
  Status ReadOffset(const pugi::xml_node& f, OffsetFrame* of) {
    of->node = f;
    of->parent_path = Trimmed(f.child("socket_parent").text().get());
    std::vector<double> t, o;
    MOCAP_RETURN_IF_ERROR(r_.Numbers(f, "translation", &t, 3));
    MOCAP_RETURN_IF_ERROR(r_.Numbers(f, "orientation", &o, 3));
    of->parent_from_frame.linear() = BodyFixedXyz(Eigen::Vector3d(o[0], o[1], o[2]));
    of->parent_from_frame.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
    return Status::Ok();
  }

  // A frame path as a joint or marker names it: ground, a body, or a joint's offset frame.
  Status ResolveFrame(const pugi::xml_node& where, const std::string& path_in, const std::string& joint, OsimFrame* out,
                      int depth = 0) {
    const std::string path = Trimmed(path_in);
    if (path.empty()) return r_.Error(where, "missing frame (socket_parent_frame)");
    if (depth > 16) return r_.Error(where, "frame '" + path + "' nests too deeply");
    const std::vector<std::string> parts = PathParts(path);
    if (parts.empty()) return r_.Error(where, "frame '" + path + "' does not exist");
    const OffsetFrame* of = nullptr;
    if (parts.size() == 1 && parts[0] == ground_name_) {
      out->body = -1;
      out->body_from_frame = Eigen::Isometry3d::Identity();
      return Status::Ok();
    }
    if ((parts.size() == 2 && parts[0] == "bodyset") || parts.size() == 1) {
      const int b = m_->FindBody(parts.back());
      if (b >= 0) {
        out->body = b;
        out->body_from_frame = Eigen::Isometry3d::Identity();
        return Status::Ok();
      }
    }
    if (parts.size() == 1 && !joint.empty()) {
      auto it = joint_frames_.find(joint + "/" + parts[0]);
      if (it != joint_frames_.end()) of = &it->second;
    } else if (parts.size() == 3 && parts[0] == "jointset") {
      auto it = joint_frames_.find(parts[1] + "/" + parts[2]);
      if (it != joint_frames_.end()) of = &it->second;
    }
    if (!of) return r_.Error(where, "frame '" + path + "' does not exist (no such body, ground or offset frame)");
    OsimFrame parent;
    MOCAP_RETURN_IF_ERROR(ResolveFrame(of->node, of->parent_path, "", &parent, depth + 1));
    out->body = parent.body;
    out->body_from_frame = parent.body_from_frame * of->parent_from_frame;
    return Status::Ok();
  }

  // A constraint of the ConstraintSet: enforced CoordinateCouplerConstraints
  // are kept, constraints switched off are dropped, any other is refused.
  Status ReadConstraint(const pugi::xml_node& c) {
    bool enforced = true, disabled = false;
    MOCAP_RETURN_IF_ERROR(r_.Bool(c, "isEnforced", &enforced));  // 4.x
    MOCAP_RETURN_IF_ERROR(r_.Bool(c, "isDisabled", &disabled));  // 3.x
    if (!enforced || disabled) return Status::Ok();
    if (std::string(c.name()) != "CoordinateCouplerConstraint")
      return r_.Error(c, "constraint type '" + std::string(c.name()) +
                             "' is not supported (only CoordinateCouplerConstraint is solved)");
    OsimCoupler k;
    k.name = c.attribute("name").value();
    std::istringstream in(c.child("independent_coordinate_names").text().get());
    std::vector<std::string> names;
    for (std::string n; in >> n;) names.push_back(n);
    if (names.size() != 1) return r_.Error(c, "needs one independent coordinate, has " + std::to_string(names.size()));
    const std::string dep = Trimmed(c.child("dependent_coordinate_name").text().get());
    k.independent = m_->FindCoordinate(names[0]);
    k.dependent = m_->FindCoordinate(dep);
    if (k.independent < 0) return r_.Error(c, "no coordinate '" + names[0] + "'");
    if (k.dependent < 0) return r_.Error(c, "no coordinate '" + dep + "'");
    if (k.independent == k.dependent) return r_.Error(c, "coordinate '" + dep + "' is coupled to itself");
    for (const OsimCoupler& o : m_->couplers) {
      if (o.dependent == k.dependent) return r_.Error(c, "coordinate '" + dep + "' is coupled twice");
      if (o.dependent == k.independent || o.independent == k.dependent)
        return r_.Error(c, "chained couplers (a dependent coordinate that is another's independent) are not supported");
    }
    MOCAP_RETURN_IF_ERROR(r_.Number(c, "scale_factor", &k.scale, false));
    const pugi::xml_node holder = c.child("coupled_coordinates_function");
    pugi::xml_node fn = holder.first_child();
    while (fn && fn.type() != pugi::node_element) fn = fn.next_sibling();
    if (!fn) return r_.Error(c, "missing <coupled_coordinates_function>");
    MOCAP_RETURN_IF_ERROR(ReadFunction(r_, fn, &k.function));
    k.function.Prepare();
    m_->couplers.push_back(std::move(k));
    return Status::Ok();
  }

  Status ReadCoordinate(const pugi::xml_node& c, bool rotational, OsimJoint* joint) {
    OsimCoordinate coord;
    coord.name = c.attribute("name").value();
    coord.rotational = rotational;
    if (coord.name.empty()) return r_.Error(c, "coordinate without a name");
    if (m_->FindCoordinate(coord.name) >= 0) return r_.Error(c, "coordinate named twice");
    if (m_->coordinates.size() >= kMaxItems) return r_.Error(c, "too many coordinates");
    MOCAP_RETURN_IF_ERROR(r_.Number(c, "default_value", &coord.default_value, false));
    if (c.child("range")) {
      std::vector<double> range;
      MOCAP_RETURN_IF_ERROR(r_.Numbers(c, "range", &range, 2, Reader::Infinite::kAllowed));
      if (range[0] > range[1]) return r_.Error(c, "range min > max");
      coord.range_min = range[0];
      coord.range_max = range[1];
    }
    MOCAP_RETURN_IF_ERROR(r_.Bool(c, "clamped", &coord.clamped));
    MOCAP_RETURN_IF_ERROR(r_.Bool(c, "locked", &coord.locked));
    bool prescribed = false;
    MOCAP_RETURN_IF_ERROR(r_.Bool(c, "prescribed", &prescribed));
    if (prescribed && c.child("prescribed_function").first_child())
      return r_.Error(c, "prescribed coordinates are not supported");
    if (c.child("motion_type")) {
      const std::string mt = Trimmed(c.child("motion_type").text().get());
      if (mt == "translational")
        coord.rotational = false;
      else if (mt == "rotational")
        coord.rotational = true;
      else if (!mt.empty())
        return r_.Error(c, "motion_type '" + mt + "' is not supported");
    }
    joint->coordinates.push_back(static_cast<int>(m_->coordinates.size()));
    m_->coordinates.push_back(coord);
    return Status::Ok();
  }

  Status ReadJoint(const pugi::xml_node& j, OsimJoint* joint) {
    joint->name = j.attribute("name").value();
    joint->type = j.name();
    const std::string& type = joint->type;
    static const char* kTypes[] = {"CustomJoint",    "PinJoint",    "WeldJoint", "BallJoint",
                                   "UniversalJoint", "SliderJoint", "FreeJoint", "PlanarJoint"};
    if (std::find_if(std::begin(kTypes), std::end(kTypes), [&](const char* t) { return type == t; }) ==
        std::end(kTypes))
      return r_.Error(j, "unsupported joint type '" + type + "'");
    if (joint->name.empty()) return r_.Error(j, "joint without a name");
    if (j.child("reverse") && Trimmed(j.child("reverse").text().get()) == "true")
      return r_.Error(j, "reversed joints are not supported");
    MOCAP_RETURN_IF_ERROR(ResolveFrame(j, j.child("socket_parent_frame").text().get(), joint->name, &joint->parent));
    MOCAP_RETURN_IF_ERROR(ResolveFrame(j, j.child("socket_child_frame").text().get(), joint->name, &joint->child));
    if (joint->child.body < 0) return r_.Error(j, "the child frame is on ground");
    joint->child_body = joint->child.body;

    std::vector<pugi::xml_node> coords;
    for (pugi::xml_node c : j.child("coordinates").children())
      if (c.type() == pugi::node_element) {
        if (std::string(c.name()) != "Coordinate") return r_.Error(c, "unsupported coordinate type");
        coords.push_back(c);
      }
    // Axis layout per joint type: rotation axes 0..2, translation 3..5 (in P).
    const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(), Z = Eigen::Vector3d::UnitZ();
    for (int i = 0; i < 3; ++i) joint->axes[i].axis = i == 0 ? X : (i == 1 ? Y : Z);
    for (int i = 3; i < 6; ++i) joint->axes[i].axis = i == 3 ? X : (i == 4 ? Y : Z);
    auto expect = [&](size_t n) -> Status {
      if (coords.size() != n)
        return r_.Error(j, type + " needs " + std::to_string(n) + " coordinates, has " + std::to_string(coords.size()));
      return Status::Ok();
    };
    // (axis slot, axis direction) per coordinate, for the fixed joint types.
    std::vector<std::pair<int, Eigen::Vector3d>> slots;
    if (type == "PinJoint")
      slots = {{2, Z}};
    else if (type == "WeldJoint")
      slots = {};
    else if (type == "SliderJoint")
      slots = {{3, X}};
    else if (type == "UniversalJoint")
      slots = {{0, X}, {1, Y}};
    else if (type == "BallJoint")
      slots = {{0, X}, {1, Y}, {2, Z}};
    else if (type == "FreeJoint")
      slots = {{0, X}, {1, Y}, {2, Z}, {3, X}, {4, Y}, {5, Z}};
    else if (type == "PlanarJoint")
      slots = {{2, Z}, {3, X}, {4, Y}};
    if (type != "CustomJoint") {
      MOCAP_RETURN_IF_ERROR(expect(slots.size()));
      for (size_t k = 0; k < slots.size(); ++k) {
        MOCAP_RETURN_IF_ERROR(ReadCoordinate(coords[k], slots[k].first < 3, joint));
        OsimTransformAxis& a = joint->axes[slots[k].first];
        a.axis = slots[k].second;
        a.coordinate = joint->coordinates.back();
        a.function.type = OsimFunctionType::kLinear;
        a.function.coefficients = {1.0, 0.0};
      }
      return Status::Ok();
    }
    // CustomJoint: the coordinate's kind follows the first axis that uses it.
    const pugi::xml_node st = j.child("SpatialTransform");
    if (!st) return r_.Error(j, "missing <SpatialTransform>");
    static const char* kAxisNames[] = {"rotation1",    "rotation2",    "rotation3",
                                       "translation1", "translation2", "translation3"};
    std::vector<pugi::xml_node> axis_nodes(6);
    for (pugi::xml_node t : st.children()) {
      if (t.type() != pugi::node_element) continue;
      if (std::string(t.name()) != "TransformAxis") return r_.Error(t, "unsupported element in <SpatialTransform>");
      const std::string an = t.attribute("name").value();
      int slot = -1;
      for (int i = 0; i < 6; ++i)
        if (an == kAxisNames[i]) slot = i;
      if (slot < 0) return r_.Error(t, "TransformAxis name must be rotation1..3 / translation1..3");
      if (axis_nodes[slot]) return r_.Error(t, "TransformAxis given twice");
      axis_nodes[slot] = t;
    }
    std::vector<std::string> coord_names;
    for (const auto& c : coords) coord_names.push_back(c.attribute("name").value());
    std::vector<int> kind(coords.size(), -1);  // 1 rotational, 0 translational
    std::vector<int> axis_coord(6, -1);
    for (int i = 0; i < 6; ++i) {
      const pugi::xml_node t = axis_nodes[i];
      OsimTransformAxis& a = joint->axes[i];
      a.function.type = OsimFunctionType::kConstant;
      a.function.value = 0.0;
      if (!t) continue;
      std::vector<double> ax;
      MOCAP_RETURN_IF_ERROR(r_.Numbers(t, "axis", &ax, 3));
      Eigen::Vector3d axis(ax[0], ax[1], ax[2]);
      if (axis.norm() < 1e-12) return r_.Error(t, "zero axis");
      a.axis = axis.normalized();
      std::istringstream in(t.child("coordinates").text().get());
      std::vector<std::string> names;
      std::string nm;
      while (in >> nm) names.push_back(nm);
      if (names.size() > 1) return r_.Error(t, "a function of several coordinates is not supported");
      pugi::xml_node fn;
      MOCAP_RETURN_IF_ERROR(FindFunction(r_, t, &fn));
      MOCAP_RETURN_IF_ERROR(ReadFunction(r_, fn, &a.function));
      if (names.size() == 1) {
        const auto it = std::find(coord_names.begin(), coord_names.end(), names[0]);
        if (it == coord_names.end())
          return r_.Error(t, "coordinate '" + names[0] + "' is not one of joint '" + joint->name + "'");
        const int k = static_cast<int>(it - coord_names.begin());
        axis_coord[i] = k;
        if (kind[k] < 0) kind[k] = i < 3 ? 1 : 0;
      }
    }
    for (size_t k = 0; k < coords.size(); ++k) {
      MOCAP_RETURN_IF_ERROR(ReadCoordinate(coords[k], kind[k] != 0, joint));
    }
    for (int i = 0; i < 6; ++i)
      if (axis_coord[i] >= 0) joint->axes[i].coordinate = joint->coordinates[axis_coord[i]];
    for (int i = 0; i < 6; ++i) joint->axes[i].function.Prepare();
    return Status::Ok();
  }

  // Orders joints so each parent body is placed before its children.
  Status SortJoints(const pugi::xml_node& model, std::vector<OsimJoint>* joints) {
    const size_t nb = m_->bodies.size();
    std::vector<int> parent_joint(nb, -1);
    for (size_t i = 0; i < joints->size(); ++i) {
      const int b = (*joints)[i].child_body;
      if (parent_joint[b] >= 0)
        return r_.Error(model,
                        "body '" + m_->bodies[b] + "' is the child of two joints (closed loops are not supported)");
      parent_joint[b] = static_cast<int>(i);
    }
    std::vector<OsimJoint> sorted;
    std::vector<char> placed(nb, 0);
    bool progress = true;
    while (sorted.size() < joints->size() && progress) {
      progress = false;
      for (auto& j : *joints) {
        if (placed[j.child_body]) continue;
        if (j.parent.body >= 0 && !placed[j.parent.body]) continue;
        placed[j.child_body] = 1;
        sorted.push_back(j);
        progress = true;
      }
    }
    for (size_t b = 0; b < nb; ++b)
      if (!placed[b]) return r_.Error(model, "body '" + m_->bodies[b] + "' is not connected to ground by joints");
    *joints = std::move(sorted);
    return Status::Ok();
  }

  const Reader& r_;
  OsimModel* m_;
  std::string ground_name_;
  std::map<std::string, OffsetFrame> joint_frames_;
};

Status ReadIkTasks(const Reader& r, const pugi::xml_node& tasks, const std::string& coord_file, OsimIkSetup* setup);

Status LoadXml(const std::string& name, const std::string& text, pugi::xml_document* doc) {
  const pugi::xml_parse_result res = doc->load_buffer(text.data(), text.size());
  if (!res) return FileError(name, "byte " + std::to_string(res.offset), std::string("XML: ") + res.description());
  return Status::Ok();
}

}  // namespace

Status ParseOsimModel(const std::string& name, const std::string& text, OsimModel* model) {
  *model = OsimModel();
  pugi::xml_document doc;
  MOCAP_RETURN_IF_ERROR(LoadXml(name, text, &doc));
  const pugi::xml_node root = doc.child("OpenSimDocument");
  if (!root) return FileError(name, "", "not an OpenSim document (no <OpenSimDocument>)");
  const int version = root.attribute("Version").as_int(0);
  if (version < 40000)
    return FileError(name, "OpenSimDocument",
                     "Version " + std::to_string(version) + " is not supported (need >= 40000, an OpenSim 4 model)");
  const pugi::xml_node m = root.child("Model");
  if (!m) return FileError(name, "OpenSimDocument", "no <Model>");
  Reader r(name);
  ModelReader reader(r, model);
  Status s = reader.Read(m);
  if (!s.ok()) *model = OsimModel();
  return s;
}

Status ReadOsimModel(const std::string& path, OsimModel* model) {
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text, uint64_t{256} << 20));
  return ParseOsimModel(path, text, model);
}

std::string OsimIkSetup::Resolve(const std::string& file) const {
  if (file.empty() || directory.empty() || std::filesystem::path(file).is_absolute()) return file;
  return (std::filesystem::path(directory) / file).string();
}

Status ParseOsimIkSetup(const std::string& name, const std::string& text, OsimIkSetup* setup) {
  *setup = OsimIkSetup();
  pugi::xml_document doc;
  MOCAP_RETURN_IF_ERROR(LoadXml(name, text, &doc));
  const pugi::xml_node tool = doc.child("OpenSimDocument").child("InverseKinematicsTool");
  if (!tool) return FileError(name, "", "not an IK setup (no <OpenSimDocument><InverseKinematicsTool>)");
  Reader r(name);
  setup->name = tool.attribute("name").value();
  setup->model_file = Trimmed(tool.child("model_file").text().get());
  setup->marker_file = Trimmed(tool.child("marker_file").text().get());
  setup->output_motion_file = Trimmed(tool.child("output_motion_file").text().get());
  MOCAP_RETURN_IF_ERROR(
      r.Number(tool, "constraint_weight", &setup->constraint_weight, false, Reader::Infinite::kAllowed));
  if (setup->constraint_weight < 0) return r.Error(tool, "constraint_weight must be >= 0 (Inf: enforced exactly)");
  MOCAP_RETURN_IF_ERROR(r.Number(tool, "accuracy", &setup->accuracy, false));
  if (!(setup->accuracy > 0)) return r.Error(tool, "accuracy must be > 0");
  if (tool.child("time_range")) {
    std::vector<double> tr;
    MOCAP_RETURN_IF_ERROR(r.Numbers(tool, "time_range", &tr, 2, Reader::Infinite::kAllowed));
    if (tr[0] > tr[1]) return r.Error(tool, "time_range start > end");
    setup->has_time_range = true;
    setup->time_start = tr[0];
    setup->time_end = tr[1];
  }
  const std::string coord_file = Trimmed(tool.child("coordinate_file").text().get());
  pugi::xml_node task_set = tool.child("IKTaskSet");
  pugi::xml_document task_doc;
  std::string task_name = name;
  if (const std::string file = Trimmed(task_set.attribute("file").value()); task_set && !file.empty()) {
    // OpenSim 3.x: <IKTaskSet file="..."/>, relative to the setup's folder.
    std::filesystem::path path(file);
    if (!path.is_absolute()) path = std::filesystem::path(name).parent_path() / path;
    task_name = path.string();
    std::string task_text;
    MOCAP_RETURN_IF_ERROR(ReadFileText(task_name, &task_text, uint64_t{64} << 20));
    MOCAP_RETURN_IF_ERROR(LoadXml(task_name, task_text, &task_doc));
    task_set = task_doc.child("OpenSimDocument").child("IKTaskSet");
    if (!task_set) task_set = task_doc.child("IKTaskSet");
    if (!task_set) return FileError(task_name, "", "no <IKTaskSet> (named by " + name + ")");
  }
  Reader tr(task_name);
  return ReadIkTasks(tr, task_set.child("objects"), coord_file, setup);
}

namespace {

Status ReadIkTasks(const Reader& r, const pugi::xml_node& tasks, const std::string& coord_file, OsimIkSetup* setup) {
  for (pugi::xml_node t : tasks.children()) {
    if (t.type() != pugi::node_element) continue;
    const std::string type = t.name();
    const std::string tn = t.attribute("name").value();
    if (tn.empty()) return r.Error(t, "task without a name");
    if (setup->marker_tasks.size() + setup->coordinate_tasks.size() >= kMaxItems) return r.Error(t, "too many tasks");
    double weight = 1.0;
    bool apply = true;
    MOCAP_RETURN_IF_ERROR(r.Number(t, "weight", &weight, false));
    MOCAP_RETURN_IF_ERROR(r.Bool(t, "apply", &apply));
    if (weight < 0) return r.Error(t, "negative weight");
    if (type == "IKMarkerTask") {
      setup->marker_tasks.push_back({tn, apply, weight});
    } else if (type == "IKCoordinateTask") {
      OsimIkCoordinateTask ct;
      ct.name = tn;
      ct.apply = apply;
      ct.weight = weight;
      if (t.child("value_type")) ct.value_type = Trimmed(t.child("value_type").text().get());
      MOCAP_RETURN_IF_ERROR(r.Number(t, "value", &ct.value, false));
      if (ct.value_type == "from_file") {
        if (apply) return r.Error(t, "value_type from_file is not supported (coordinate_file '" + coord_file + "')");
      } else if (ct.value_type != "default_value" && ct.value_type != "manual_value") {
        return r.Error(t, "unknown value_type '" + ct.value_type + "'");
      }
      setup->coordinate_tasks.push_back(ct);
    } else {
      return r.Error(t, "unsupported task type '" + type + "'");
    }
  }
  return Status::Ok();
}

}  // namespace

Status ReadOsimIkSetup(const std::string& path, OsimIkSetup* setup) {
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text, uint64_t{64} << 20));
  MOCAP_RETURN_IF_ERROR(ParseOsimIkSetup(path, text, setup));
  setup->directory = std::filesystem::path(path).parent_path().string();
  return Status::Ok();
}

}  // namespace mocap
