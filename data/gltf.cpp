// glTF 2.0 reader and writer over tinygltf (the Debian shared library: JSON,
// base64 and stb live inside it, so TINYGLTF_IMPLEMENTATION is not defined here).
//
// tinygltf parses the JSON and decodes buffers; it does not bounds-check
// accessors, node indices, skins or the node tree against each other, so every
// index and byte range is checked here before it is used. The GLB container is
// checked here too, before tinygltf sees it, for precise messages.
#include "data/gltf.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "data/io.h"
#include "data/kinematics.h"
#include "data/rotation.h"

namespace mocap {
namespace {

static_assert(std::endian::native == std::endian::little,
              "glTF buffers are little-endian; the accessor reader copies them as they are");

using tinygltf::Model;

// Relative spread tolerated in a "uniform" scale, and how far an animated scale
// may wander before the rigid skeleton cannot represent it.
constexpr double kScaleTolerance = 1e-3;
// frames x joints above which a file is taken to lie about its time range.
// 25M is an hour at 120 Hz for 58 joints (1.4 GB of Motion).
constexpr uint64_t kMaxMotionValues = 25'000'000;
constexpr double kDefaultFrameRate = 30.0;

// tinygltf reports several lines; a Status is one.
std::string OneLine(const std::string& text) {
  std::string out;
  bool separate = false;
  for (char c : text) {
    if (c == '\n' || c == '\r') {
      separate = !out.empty();
      continue;
    }
    if (separate) out += "; ";
    separate = false;
    out += c;
  }
  while (!out.empty() && (out.back() == ' ' || out.back() == ';')) out.pop_back();
  return out;
}

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string NodeLabel(const Model& model, int node) {
  std::string label = "node " + std::to_string(node);
  if (node >= 0 && node < static_cast<int>(model.nodes.size()) && !model.nodes[node].name.empty())
    label += " '" + model.nodes[node].name + "'";
  return label;
}

uint32_t LittleU32(const uint8_t* p) {
  return uint32_t{p[0]} | uint32_t{p[1]} << 8 | uint32_t{p[2]} << 16 | uint32_t{p[3]} << 24;
}

// ---------------------------------------------------------------------------
// Loading

// The GLB layout (spec section 4.4): 12-byte header (magic, version, length),
// then a JSON chunk and an optional BIN chunk, each an 8-byte header (length,
// type) and its data. Returns the GLB's own length (bytes past it are ignored).
Status CheckGlbContainer(const std::string& path, const std::vector<uint8_t>& bytes, uint32_t* glb_length) {
  const uint64_t size = bytes.size();
  if (size < 12)
    return FileError(path, "GLB header", "file has " + std::to_string(size) + " bytes, fewer than the 12-byte header");
  if (std::memcmp(bytes.data(), "glTF", 4) != 0)
    return FileError(path, "GLB header", "wrong magic (expected \"glTF\"): not a binary glTF file");
  const uint32_t version = LittleU32(&bytes[4]);
  if (version != 2) return FileError(path, "GLB header", "version " + std::to_string(version) + ", expected 2");
  const uint64_t length = LittleU32(&bytes[8]);
  if (length > size)
    return FileError(
        path, "GLB header",
        "length says " + std::to_string(length) + " bytes but the file has " + std::to_string(size) + " (truncated?)");
  if (length < 20)
    return FileError(path, "GLB header", "length " + std::to_string(length) + " leaves no room for the JSON chunk");
  const uint64_t json_length = LittleU32(&bytes[12]);
  if (LittleU32(&bytes[16]) != 0x4E4F534Au) return FileError(path, "GLB chunk 0", "type is not JSON");
  if (json_length == 0) return FileError(path, "GLB chunk 0 (JSON)", "chunk length is 0: no JSON");
  if (20 + json_length > length)
    return FileError(path, "GLB chunk 0 (JSON)",
                     "chunk length " + std::to_string(json_length) + " runs past the end of the " +
                         std::to_string(length) + "-byte GLB");
  const uint64_t bin_at = 20 + json_length;
  if (bin_at < length) {
    if (bin_at + 8 > length) return FileError(path, "GLB chunk 1 (BIN)", "chunk header is cut off");
    const uint64_t bin_length = LittleU32(&bytes[bin_at]);
    if (LittleU32(&bytes[bin_at + 4]) != 0x004E4942u) return FileError(path, "GLB chunk 1", "type is not BIN");
    if (bin_at + 8 + bin_length > length)
      return FileError(path, "GLB chunk 1 (BIN)",
                       "chunk length " + std::to_string(bin_length) + " runs past the end of the " +
                           std::to_string(length) + "-byte GLB");
  }
  *glb_length = static_cast<uint32_t>(length);
  return Status::Ok();
}

// Encoded bytes of images that came from a URI (data URI or external file), by
// image index. Images in a bufferView are read later, with bounds checks:
// tinygltf hands the callback a pointer into the buffer it has not checked.
using ImageBytes = std::map<int, std::vector<unsigned char>>;

bool KeepEncodedImage(tinygltf::Image* image, const int index, std::string*, std::string*, int, int,
                      const unsigned char* bytes, int size, void* user) {
  if (image->bufferView < 0 && bytes != nullptr && size > 0)
    (*static_cast<ImageBytes*>(user))[index].assign(bytes, bytes + size);
  return true;  // no decoding: we keep the PNG/JPEG bytes as they are
}

Status LoadModel(const std::string& path, Model* model, ImageBytes* images) {
  std::vector<uint8_t> bytes;
  MOCAP_RETURN_IF_ERROR(ReadFileBytes(path, &bytes));
  if (bytes.empty()) return FileError(path, "", "file is empty");
  if (bytes.size() > std::numeric_limits<uint32_t>::max())
    return FileError(path, "", "file is larger than the 4 GiB glTF allows");
  const bool binary = (bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0) || FileExtension(path) == ".glb";
  uint32_t length = static_cast<uint32_t>(bytes.size());
  if (binary) MOCAP_RETURN_IF_ERROR(CheckGlbContainer(path, bytes, &length));

  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&KeepEncodedImage, images);
  std::string err, warn;
  const std::string base_dir = std::filesystem::path(path).parent_path().string();
  bool ok = false;
  try {
    if (binary)
      ok = loader.LoadBinaryFromMemory(model, &err, &warn, bytes.data(), length, base_dir);
    else
      ok =
          loader.LoadASCIIFromString(model, &err, &warn, reinterpret_cast<const char*>(bytes.data()), length, base_dir);
  } catch (const std::exception& e) {
    ok = false;
    err = e.what();
  } catch (...) {
    ok = false;
    err = "unknown exception in tinygltf";
  }
  if (!ok) {
    std::string cause = OneLine(err.empty() ? warn : err);
    if (cause.empty()) cause = "tinygltf could not parse it";
    return FileError(path, binary ? "GLB JSON" : "glTF JSON", cause);
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------
// Accessors

int NumComponents(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      return 0;  // MAT2/MAT3 are never read here (their columns may be padded)
  }
}

const char* TypeName(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return "SCALAR";
    case TINYGLTF_TYPE_VEC2:
      return "VEC2";
    case TINYGLTF_TYPE_VEC3:
      return "VEC3";
    case TINYGLTF_TYPE_VEC4:
      return "VEC4";
    case TINYGLTF_TYPE_MAT2:
      return "MAT2";
    case TINYGLTF_TYPE_MAT3:
      return "MAT3";
    case TINYGLTF_TYPE_MAT4:
      return "MAT4";
    default:
      return "?";
  }
}

int ComponentBytes(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

// kRaw: integers keep their values (indices, joint indices). kUnit: integers
// map to [0, 1] or [-1, 1] as glTF's normalized integers do (weights, rotations, uvs).
enum class Ints { kRaw, kUnit };

struct AccessorData {
  size_t count = 0;
  int components = 0;
  std::vector<double> values;  // count * components, element-major
  const double* at(size_t i) const { return values.data() + i * components; }
};

// Reads accessor `index` as `what` (for messages), which must be of `type` and
// one of `component_types`. Every byte range is checked against its bufferView
// and buffer; the output is bounded by the buffer's size.
Status ReadAccessor(const std::string& path, const Model& model, int index, const std::string& what, int type,
                    std::initializer_list<int> component_types, Ints ints, AccessorData* out) {
  const std::string place = what + " (accessor " + std::to_string(index) + ")";
  if (index < 0 || index >= static_cast<int>(model.accessors.size()))
    return FileError(path, what, "refers to accessor " + std::to_string(index) + ", which does not exist");
  const tinygltf::Accessor& acc = model.accessors[index];
  if (acc.type != type)
    return FileError(path, place, std::string("is ") + TypeName(acc.type) + ", expected " + TypeName(type));
  if (std::find(component_types.begin(), component_types.end(), acc.componentType) == component_types.end())
    return FileError(path, place, "component type " + std::to_string(acc.componentType) + " is not allowed here");
  if (acc.sparse.isSparse) return FileError(path, place, "sparse accessors are not supported");
  if (acc.count == 0) return FileError(path, place, "has no elements");
  if (acc.bufferView < 0 || acc.bufferView >= static_cast<int>(model.bufferViews.size()))
    return FileError(path, place, "has no valid bufferView (" + std::to_string(acc.bufferView) + ")");
  const tinygltf::BufferView& view = model.bufferViews[acc.bufferView];
  const std::string view_place = "bufferView " + std::to_string(acc.bufferView);
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size()))
    return FileError(path, view_place, "refers to buffer " + std::to_string(view.buffer) + ", which does not exist");
  const std::vector<unsigned char>& buffer = model.buffers[view.buffer].data;
  if (view.byteOffset > buffer.size() || view.byteLength > buffer.size() - view.byteOffset)
    return FileError(path, view_place,
                     "bytes " + std::to_string(view.byteOffset) + " + " + std::to_string(view.byteLength) +
                         " run past the end of buffer " + std::to_string(view.buffer) + " (" +
                         std::to_string(buffer.size()) + " bytes)");
  const int components = NumComponents(type);
  const int component_bytes = ComponentBytes(acc.componentType);
  const uint64_t element_bytes = uint64_t(components) * component_bytes;
  const uint64_t stride = view.byteStride != 0 ? view.byteStride : element_bytes;
  if (stride < element_bytes || stride > 256)
    return FileError(path, view_place,
                     "byteStride " + std::to_string(view.byteStride) + " does not fit " +
                         std::to_string(element_bytes) + "-byte elements");
  // count <= byteLength keeps the products below from overflowing.
  if (acc.count > view.byteLength || acc.byteOffset > view.byteLength ||
      (acc.count - 1) * stride + element_bytes > view.byteLength - acc.byteOffset)
    return FileError(path, place,
                     std::to_string(acc.count) + " elements from byte " + std::to_string(acc.byteOffset) +
                         " run past the end of " + view_place + " (" + std::to_string(view.byteLength) + " bytes)");

  const uint8_t* base = buffer.data() + view.byteOffset + acc.byteOffset;
  out->count = acc.count;
  out->components = components;
  out->values.resize(acc.count * components);
  const bool unit = ints == Ints::kUnit;
  for (size_t i = 0; i < acc.count; ++i) {
    for (int c = 0; c < components; ++c) {
      const uint8_t* p = base + i * stride + size_t(c) * component_bytes;
      double v = 0;
      switch (acc.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: {
          float f;
          std::memcpy(&f, p, 4);
          v = f;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
          v = unit ? p[0] / 255.0 : p[0];
          break;
        case TINYGLTF_COMPONENT_TYPE_BYTE: {
          const double b = static_cast<int8_t>(p[0]);
          v = unit ? std::max(b / 127.0, -1.0) : b;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
          uint16_t s;
          std::memcpy(&s, p, 2);
          v = unit ? s / 65535.0 : s;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_SHORT: {
          int16_t s;
          std::memcpy(&s, p, 2);
          v = unit ? std::max(s / 32767.0, -1.0) : s;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
          uint32_t u;
          std::memcpy(&u, p, 4);
          v = u;
          break;
        }
      }
      out->values[i * components + c] = v;
    }
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------
// Node tree and transforms

// A node's local transform as glTF gives it: T * R * S.
struct Trs {
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Quaterniond r = Eigen::Quaterniond::Identity();
  Eigen::Vector3d s = Eigen::Vector3d::Ones();
};

// parent[n] = the node whose children list holds n, or -1 for top-level nodes.
Status BuildParents(const std::string& path, const Model& model, std::vector<int>* parent) {
  const int n = static_cast<int>(model.nodes.size());
  parent->assign(n, -1);
  for (int i = 0; i < n; ++i) {
    for (int c : model.nodes[i].children) {
      if (c < 0 || c >= n)
        return FileError(path, NodeLabel(model, i), "child " + std::to_string(c) + " does not exist");
      if (c == i || (*parent)[c] != -1)
        return FileError(path, NodeLabel(model, c), "has more than one parent (the node tree must be a forest)");
      (*parent)[c] = i;
    }
  }
  // One parent each, so a cycle is a loop of parents: walk up from every node,
  // remembering which walk first reached each node.
  std::vector<int> reached_by(n, -1);
  for (int i = 0; i < n; ++i) {
    for (int p = i; p >= 0 && reached_by[p] != i; p = (*parent)[p]) {
      if (reached_by[p] >= 0) break;  // an earlier walk went on from here to a root
      reached_by[p] = i;
      if ((*parent)[p] >= 0 && reached_by[(*parent)[p]] == i)
        return FileError(path, NodeLabel(model, i), "the node hierarchy has a cycle");
    }
  }
  return Status::Ok();
}

Status NodeRest(const std::string& path, const Model& model, int index, Trs* out) {
  const tinygltf::Node& node = model.nodes[index];
  const std::string place = NodeLabel(model, index);
  *out = Trs();
  if (node.matrix.size() == 16) {
    Eigen::Matrix4d m;
    for (int i = 0; i < 16; ++i) m(i % 4, i / 4) = node.matrix[i];  // column-major
    if (!m.allFinite()) return FileError(path, place, "matrix is not finite");
    if (m.row(3).head<3>().cwiseAbs().maxCoeff() > 1e-9 || std::abs(m(3, 3) - 1.0) > 1e-9)
      return FileError(path, place, "matrix is not affine (last row is not 0 0 0 1)");
    const Eigen::Matrix3d a = m.topLeftCorner<3, 3>();
    out->t = m.topRightCorner<3, 1>();
    out->s = a.colwise().norm().transpose();
    if (out->s.minCoeff() < 1e-12) return FileError(path, place, "matrix has a zero scale");
    if (a.determinant() < 0) return FileError(path, place, "matrix mirrors (negative scale), which is not supported");
    const Eigen::Matrix3d rot = a * out->s.cwiseInverse().asDiagonal();
    if ((rot.transpose() * rot - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-4)
      return FileError(path, place, "matrix has shear, which a rigid skeleton cannot represent");
    out->r = Eigen::Quaterniond(rot).normalized();
    return Status::Ok();
  }
  if (!node.matrix.empty()) return FileError(path, place, "matrix must have 16 numbers");
  if (node.translation.size() == 3) {
    out->t = Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]);
  } else if (!node.translation.empty()) {
    return FileError(path, place, "translation must have 3 numbers");
  }
  if (node.rotation.size() == 4) {
    out->r = Eigen::Quaterniond(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
    if (!out->r.coeffs().allFinite() || out->r.norm() < 1e-6)
      return FileError(path, place, "rotation is not a finite non-zero quaternion");
    out->r.normalize();
  } else if (!node.rotation.empty()) {
    return FileError(path, place, "rotation must have 4 numbers");
  }
  if (node.scale.size() == 3) {
    out->s = Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]);
  } else if (!node.scale.empty()) {
    return FileError(path, place, "scale must have 3 numbers");
  }
  if (!out->t.allFinite() || !out->s.allFinite()) return FileError(path, place, "transform is not finite");
  return Status::Ok();
}

// The scale's mean when its components agree within kScaleTolerance (relative).
bool UniformScale(const Eigen::Vector3d& s, double* uniform) {
  const double mean = s.mean();
  if (!(mean > 0)) return false;
  if ((s.array() - mean).abs().maxCoeff() > kScaleTolerance * mean) return false;
  *uniform = mean;
  return true;
}

std::string VecText(const Eigen::Vector3d& v) { return "(" + Num(v.x()) + ", " + Num(v.y()) + ", " + Num(v.z()) + ")"; }

// ---------------------------------------------------------------------------
// Animation channels

enum class TargetPath { kTranslation, kRotation, kScale };
enum class Interpolation { kLinear, kStep, kCubicSpline };

struct Channel {
  int node = -1;
  TargetPath target = TargetPath::kTranslation;
  Interpolation interpolation = Interpolation::kLinear;
  std::string place;  // for messages
  std::vector<double> times;
  int dim = 3;                 // 3 (translation, scale) or 4 (rotation x y z w)
  std::vector<double> values;  // per key: value, or for CUBICSPLINE in-tangent, value, out-tangent

  const double* Value(size_t key, int which = 1) const {
    const size_t element = interpolation == Interpolation::kCubicSpline ? 3 * key + which : key;
    return values.data() + element * dim;
  }
  // The value at time t (seconds): clamped outside the keys; rotations normalized.
  Eigen::Vector4d Sample(double t) const;
};

Eigen::Vector4d Channel::Sample(double t) const {
  Eigen::Vector4d out = Eigen::Vector4d::Zero();
  auto load = [&](const double* p) {
    Eigen::Vector4d v = Eigen::Vector4d::Zero();
    for (int c = 0; c < dim; ++c) v[c] = p[c];
    return v;
  };
  const size_t n = times.size();
  if (n == 1 || t <= times.front()) {
    out = load(Value(0));
  } else if (t >= times.back()) {
    out = load(Value(n - 1));
  } else {
    const size_t k = static_cast<size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin()) - 1;
    const double dt = times[k + 1] - times[k];
    const double s = dt > 0 ? (t - times[k]) / dt : 0.0;
    switch (interpolation) {
      case Interpolation::kStep:
        out = load(Value(k));
        break;
      case Interpolation::kLinear: {
        const Eigen::Vector4d a = load(Value(k)), b = load(Value(k + 1));
        if (target == TargetPath::kRotation) {
          const Eigen::Quaterniond q =
              Slerp(Eigen::Quaterniond(a[3], a[0], a[1], a[2]), Eigen::Quaterniond(b[3], b[0], b[1], b[2]), s);
          out = Eigen::Vector4d(q.x(), q.y(), q.z(), q.w());
        } else {
          out = a + s * (b - a);
        }
        break;
      }
      case Interpolation::kCubicSpline: {
        // Cubic Hermite (glTF 2.0, appendix C): tangents are per second, so
        // they are scaled by the key interval dt.
        const double s2 = s * s, s3 = s2 * s;
        out = (2 * s3 - 3 * s2 + 1) * load(Value(k, 1)) + (s3 - 2 * s2 + s) * dt * load(Value(k, 2)) +
              (-2 * s3 + 3 * s2) * load(Value(k + 1, 1)) + (s3 - s2) * dt * load(Value(k + 1, 0));
        break;
      }
    }
  }
  if (target == TargetPath::kRotation) {
    const double norm = out.norm();
    out = norm > 1e-12 ? Eigen::Vector4d(out / norm) : Eigen::Vector4d(0, 0, 0, 1);
  }
  return out;
}

struct AnimationChannels {
  std::vector<Channel> channels;  // translation/rotation/scale ones only
  int num_channels = 0;           // all of the animation's channels
  int num_keys = 0;
  std::vector<std::string> interpolations;
};

Status ReadChannels(const std::string& path, const Model& model, int animation, AnimationChannels* out) {
  const tinygltf::Animation& anim = model.animations[animation];
  out->num_channels = static_cast<int>(anim.channels.size());
  const int num_nodes = static_cast<int>(model.nodes.size());
  for (size_t ci = 0; ci < anim.channels.size(); ++ci) {
    const tinygltf::AnimationChannel& ch = anim.channels[ci];
    std::string place = "animation " + std::to_string(animation) + ", channel " + std::to_string(ci);
    if (ch.sampler < 0 || ch.sampler >= static_cast<int>(anim.samplers.size()))
      return FileError(path, place, "refers to sampler " + std::to_string(ch.sampler) + ", which does not exist");
    const tinygltf::AnimationSampler& sampler = anim.samplers[ch.sampler];
    Channel c;
    if (sampler.interpolation.empty() || sampler.interpolation == "LINEAR") {
      c.interpolation = Interpolation::kLinear;
    } else if (sampler.interpolation == "STEP") {
      c.interpolation = Interpolation::kStep;
    } else if (sampler.interpolation == "CUBICSPLINE") {
      c.interpolation = Interpolation::kCubicSpline;
    } else {
      return FileError(path, place, "unknown interpolation '" + sampler.interpolation + "'");
    }
    const std::string mode = sampler.interpolation.empty() ? "LINEAR" : sampler.interpolation;
    if (std::find(out->interpolations.begin(), out->interpolations.end(), mode) == out->interpolations.end())
      out->interpolations.push_back(mode);
    if (ch.target_path == "translation") {
      c.target = TargetPath::kTranslation;
    } else if (ch.target_path == "rotation") {
      c.target = TargetPath::kRotation;
    } else if (ch.target_path == "scale") {
      c.target = TargetPath::kScale;
    } else {
      continue;  // morph weights (and extension paths) do not move joints
    }
    if (ch.target_node < 0) continue;  // targets something an extension names
    if (ch.target_node >= num_nodes)
      return FileError(path, place, "targets node " + std::to_string(ch.target_node) + ", which does not exist");
    c.node = ch.target_node;
    place += " (" + NodeLabel(model, c.node) + " " + ch.target_path + ")";
    c.place = place;

    AccessorData input, output;
    MOCAP_RETURN_IF_ERROR(ReadAccessor(path, model, sampler.input, place + ": key times", TINYGLTF_TYPE_SCALAR,
                                       {TINYGLTF_COMPONENT_TYPE_FLOAT}, Ints::kRaw, &input));
    c.times = std::move(input.values);
    for (size_t k = 0; k < c.times.size(); ++k) {
      if (!std::isfinite(c.times[k])) return FileError(path, place, "key time " + std::to_string(k) + " is not finite");
      if (k > 0 && c.times[k] < c.times[k - 1])
        return FileError(path, place, "key times decrease at key " + std::to_string(k));
    }
    out->num_keys = std::max(out->num_keys, static_cast<int>(c.times.size()));
    if (c.target == TargetPath::kRotation) {
      c.dim = 4;
      MOCAP_RETURN_IF_ERROR(ReadAccessor(
          path, model, sampler.output, place + ": values", TINYGLTF_TYPE_VEC4,
          {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
           TINYGLTF_COMPONENT_TYPE_SHORT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
          Ints::kUnit, &output));
    } else {
      MOCAP_RETURN_IF_ERROR(ReadAccessor(path, model, sampler.output, place + ": values", TINYGLTF_TYPE_VEC3,
                                         {TINYGLTF_COMPONENT_TYPE_FLOAT}, Ints::kRaw, &output));
    }
    const size_t per_key = c.interpolation == Interpolation::kCubicSpline ? 3 : 1;
    if (output.count != per_key * c.times.size())
      return FileError(path, place,
                       std::to_string(output.count) + " output values for " + std::to_string(c.times.size()) +
                           " keys (expected " + std::to_string(per_key * c.times.size()) + ")");
    c.values = std::move(output.values);
    for (size_t k = 0; k < c.times.size(); ++k) {
      for (size_t w = 0; w < per_key; ++w) {
        const double* p = c.values.data() + (k * per_key + w) * c.dim;
        for (int d = 0; d < c.dim; ++d)
          if (!std::isfinite(p[d])) return FileError(path, place, "key " + std::to_string(k) + " is not finite");
      }
      if (c.target == TargetPath::kRotation) {
        const double* q = c.Value(k);
        if (std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) < 1e-6)
          return FileError(path, place, "key " + std::to_string(k) + " is a zero quaternion");
      }
    }
    out->channels.push_back(std::move(c));
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------
// Which nodes make the skeleton

struct SkeletonPlan {
  std::vector<int> nodes;      // skeleton joint -> glTF node; parents first
  std::vector<int> parents;    // skeleton joint -> parent joint (-1 for the root)
  std::vector<int> ancestors;  // the root's non-joint ancestors, top-level node first (baked into the root)
  std::vector<char> in_skin;   // per skeleton joint: in one of `skins`
  std::vector<int> skins;      // the skins read (their joints' union is the skeleton), ascending
  std::vector<char> in_scene;  // per node: in the scene shown
};

// Depth of every node in the (acyclic) forest, without walking any chain twice.
std::vector<int> Depths(const std::vector<int>& parent) {
  std::vector<int> depth(parent.size(), -1);
  std::vector<int> chain;
  for (size_t i = 0; i < parent.size(); ++i) {
    int p = static_cast<int>(i);
    for (; p >= 0 && depth[p] < 0; p = parent[p]) chain.push_back(p);
    int d = p < 0 ? -1 : depth[p];
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) depth[*it] = ++d;
    chain.clear();
  }
  return depth;
}

// Lowest common ancestor (or self) of a and b; -1 when they sit in different trees.
int CommonAncestor(const std::vector<int>& parent, const std::vector<int>& depth, int a, int b) {
  int da = depth[a], db = depth[b];
  for (; da > db; --da) a = parent[a];
  for (; db > da; --db) b = parent[b];
  while (a != b && a >= 0) {
    a = parent[a];
    b = parent[b];
  }
  return a;
}

// Nodes of the scene shown (the default scene, else scene 0), or every node when
// the file has no scenes.
std::vector<char> SceneNodes(const Model& model) {
  const int n = static_cast<int>(model.nodes.size());
  std::vector<char> in(n, 0);
  const int scene = model.defaultScene >= 0 ? model.defaultScene : 0;
  if (model.scenes.empty() || scene >= static_cast<int>(model.scenes.size())) {
    in.assign(n, 1);
    return in;
  }
  std::vector<int> stack;
  for (int root : model.scenes[scene].nodes)
    if (root >= 0 && root < n) stack.push_back(root);
  while (!stack.empty()) {  // the node tree is a checked forest (BuildParents)
    const int node = stack.back();
    stack.pop_back();
    if (in[node]) continue;
    in[node] = 1;
    for (int c : model.nodes[node].children) stack.push_back(c);
  }
  return in;
}

// The skins of the scene's skinned mesh nodes, ascending; *fallback: there are
// none, so skin 0 alone (a skeleton without a mesh). Empty without skins.
std::vector<int> ChooseSkins(const Model& model, const std::vector<char>& in_scene, bool* fallback) {
  std::set<int> skins;
  for (size_t i = 0; i < model.nodes.size(); ++i) {
    const tinygltf::Node& node = model.nodes[i];
    if (in_scene[i] && node.mesh >= 0 && node.skin >= 0 && node.skin < static_cast<int>(model.skins.size()))
      skins.insert(node.skin);
  }
  *fallback = skins.empty() && !model.skins.empty();
  if (*fallback) skins.insert(0);
  return std::vector<int>(skins.begin(), skins.end());
}

Status PlanSkeleton(const std::string& path, const Model& model, const std::vector<int>& parent,
                    const std::vector<char>& animated, SkeletonPlan* plan) {
  const int n = static_cast<int>(model.nodes.size());
  std::vector<char> in(n, 0);
  std::vector<int> order_hint;  // the order joints keep where parents-first allows
  plan->in_scene = SceneNodes(model);
  const std::vector<char>& in_scene = plan->in_scene;
  bool fallback = false;
  plan->skins = ChooseSkins(model, in_scene, &fallback);
  std::string what;
  for (int skin_index : plan->skins) {
    const tinygltf::Skin& skin = model.skins[skin_index];
    const std::string skin_place = "skin " + std::to_string(skin_index);
    what = plan->skins.size() > 1 ? "joints of the skins" : skin_place;
    if (skin.joints.empty()) return FileError(path, skin_place, "has no joints");
    std::set<int> seen;
    for (size_t j = 0; j < skin.joints.size(); ++j) {
      const int node = skin.joints[j];
      if (node < 0 || node >= n)
        return FileError(
            path, skin_place,
            "joint " + std::to_string(j) + " refers to node " + std::to_string(node) + ", which does not exist");
      if (!seen.insert(node).second) return FileError(path, skin_place, "lists " + NodeLabel(model, node) + " twice");
      if (!in_scene[node] && !fallback)
        return FileError(
            path, skin_place,
            "joint " + std::to_string(j) + " (" + NodeLabel(model, node) + ") is not in the scene its mesh is in");
      if (!in[node]) order_hint.push_back(node);  // the first skin's order, then the joints the others add
      in[node] = 1;
    }
    if (skin.skeleton < -1 || skin.skeleton >= n)
      return FileError(path, skin_place, "skeleton root " + std::to_string(skin.skeleton) + " does not exist");
  }
  if (plan->skins.empty()) {
    what = "animated nodes";
    for (int i = 0; i < n; ++i)
      if (animated[i]) in[i] = 1;
  }
  const std::vector<int> depth = Depths(parent);
  int root = -1;
  for (int i = 0; i < n; ++i) {
    if (!in[i]) continue;
    root = root < 0 ? i : CommonAncestor(parent, depth, root, i);
    if (root < 0) return FileError(path, what, "have no common ancestor node, so they do not form one skeleton");
  }
  if (root < 0) return FileError(path, "", "no skin and no animated node: nothing to read as a skeleton");
  // An animated ancestor must move the skeleton, so it becomes the root rather than being baked.
  for (int a = parent[root]; a >= 0; a = parent[a])
    if (animated[a]) root = a;
  in[root] = 1;
  // Nodes between a joint and its nearest joint ancestor become joints too, so
  // that world positions stay right.
  for (int i = 0; i < n; ++i) {
    if (!in[i] || i == root) continue;
    for (int p = parent[i]; p >= 0 && !in[p]; p = parent[p]) in[p] = 1;
  }
  std::vector<int> stack{root};
  if (plan->skins.empty()) {
    // Without a skin the whole node tree under the root is the skeleton (leaves
    // are end points), in depth-first order.
    order_hint.clear();
    while (!stack.empty()) {
      const int node = stack.back();
      stack.pop_back();
      in[node] = 1;
      order_hint.push_back(node);
      const std::vector<int>& children = model.nodes[node].children;
      for (auto it = children.rbegin(); it != children.rend(); ++it) stack.push_back(*it);
    }
  } else {
    std::vector<char> hinted(n, 0);
    for (int node : order_hint) hinted[node] = 1;
    for (int i = 0; i < n; ++i)
      if (in[i] && !hinted[i]) order_hint.push_back(i);
  }
  // Parents first: before a node, emit its not-yet-emitted joint ancestors.
  std::vector<int> index(n, -1);
  auto emit = [&](int node) {
    std::vector<int> chain;
    for (int p = node; index[p] < 0; p = parent[p]) {
      chain.push_back(p);
      if (p == root) break;
    }
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      index[*it] = static_cast<int>(plan->nodes.size());
      plan->nodes.push_back(*it);
      plan->parents.push_back(*it == root ? -1 : index[parent[*it]]);
    }
  };
  emit(root);
  for (int node : order_hint) emit(node);
  for (int a = parent[root]; a >= 0; a = parent[a]) plan->ancestors.push_back(a);
  std::reverse(plan->ancestors.begin(), plan->ancestors.end());
  plan->in_skin.assign(plan->nodes.size(), 0);
  for (int skin : plan->skins)
    for (int node : model.skins[skin].joints) plan->in_skin[index[node]] = 1;
  return Status::Ok();
}

// Makes joint names unique and non-empty (Skeleton::Validate requires it).
std::vector<std::string> JointNames(const Model& model, const std::vector<int>& nodes) {
  std::vector<std::string> names;
  std::set<std::string> taken;
  for (int node : nodes) {
    std::string name = model.nodes[node].name.empty() ? "node_" + std::to_string(node) : model.nodes[node].name;
    if (taken.count(name)) {
      std::string unique = name + "_" + std::to_string(node);
      for (int k = 2; taken.count(unique); ++k) unique = name + "_" + std::to_string(node) + "_" + std::to_string(k);
      name = unique;
    }
    taken.insert(name);
    names.push_back(name);
  }
  return names;
}

// ---------------------------------------------------------------------------
// Meshes

std::string SniffMime(const std::vector<unsigned char>& bytes) {
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), "\x89PNG", 4) == 0) return "image/png";
  if (bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF) return "image/jpeg";
  return "";
}

// The encoded bytes and sampler of texture `texture` (a bufferView image, a
// data URI or a file beside the .gltf). An image tinygltf could not open, or
// one only an extension names, leaves out->image empty.
Status ReadTexture(const std::string& path, const Model& model, const ImageBytes& images, int texture,
                   const std::string& place, SkinnedMesh::Texture* out) {
  if (texture < 0 || texture >= static_cast<int>(model.textures.size()))
    return FileError(path, place, "texture " + std::to_string(texture) + " does not exist");
  const tinygltf::Texture& tex = model.textures[texture];
  if (tex.sampler >= 0) {
    if (tex.sampler >= static_cast<int>(model.samplers.size()))
      return FileError(path, "texture " + std::to_string(texture),
                       "sampler " + std::to_string(tex.sampler) + " does not exist");
    const tinygltf::Sampler& sampler = model.samplers[tex.sampler];
    out->mag_filter = sampler.magFilter;
    out->min_filter = sampler.minFilter;
    out->wrap_s = sampler.wrapS;
    out->wrap_t = sampler.wrapT;
  }
  const int source = tex.source;
  if (source < 0) return Status::Ok();  // e.g. only an extension's image
  if (source >= static_cast<int>(model.images.size()))
    return FileError(path, "texture " + std::to_string(texture), "image " + std::to_string(source) + " does not exist");
  const tinygltf::Image& image = model.images[source];
  const std::string image_place = "image " + std::to_string(source);
  if (image.bufferView >= 0) {
    if (image.bufferView >= static_cast<int>(model.bufferViews.size()))
      return FileError(path, image_place, "bufferView " + std::to_string(image.bufferView) + " does not exist");
    const tinygltf::BufferView& view = model.bufferViews[image.bufferView];
    if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size()))
      return FileError(path, image_place, "buffer " + std::to_string(view.buffer) + " does not exist");
    const std::vector<unsigned char>& buffer = model.buffers[view.buffer].data;
    if (view.byteOffset > buffer.size() || view.byteLength > buffer.size() - view.byteOffset)
      return FileError(path, image_place,
                       "bufferView " + std::to_string(image.bufferView) + " runs past the end of its buffer");
    out->image.assign(buffer.begin() + view.byteOffset, buffer.begin() + view.byteOffset + view.byteLength);
  } else if (auto it = images.find(source); it != images.end()) {
    out->image = it->second;
  } else {
    return Status::Ok();  // an external image tinygltf could not open: no texture
  }
  out->mime = image.mimeType.empty() ? SniffMime(out->image) : image.mimeType;
  return Status::Ok();
}

// The material of a primitive, whole: base colour (factor, texture), metallic
// and roughness, normal, occlusion and emissive maps, alpha mode, double-sided.
// Textures on another texture coordinate set than 0 are dropped (only
// TEXCOORD_0 is read).
Status ReadMaterial(const std::string& path, const Model& model, const ImageBytes& images, int material,
                    SkinnedMesh* mesh) {
  if (material < 0) return Status::Ok();
  const std::string place = "material " + std::to_string(material);
  if (material >= static_cast<int>(model.materials.size())) return FileError(path, place, "does not exist");
  const tinygltf::Material& m = model.materials[material];
  const tinygltf::PbrMetallicRoughness& pbr = m.pbrMetallicRoughness;
  mesh->material_name = m.name;
  if (pbr.baseColorFactor.size() == 4)
    for (int c = 0; c < 4; ++c) mesh->base_color_factor[c] = static_cast<float>(pbr.baseColorFactor[c]);
  mesh->metallic_factor = static_cast<float>(pbr.metallicFactor);
  mesh->roughness_factor = static_cast<float>(pbr.roughnessFactor);
  if (m.emissiveFactor.size() == 3)
    for (int c = 0; c < 3; ++c) mesh->emissive_factor[c] = static_cast<float>(m.emissiveFactor[c]);
  mesh->alpha_mode = m.alphaMode.empty() ? "OPAQUE" : m.alphaMode;
  mesh->alpha_cutoff = static_cast<float>(m.alphaCutoff);
  mesh->double_sided = m.doubleSided;
  auto read = [&](int index, int texcoord, const char* what, SkinnedMesh::Texture* out) -> Status {
    if (index < 0 || texcoord != 0) return Status::Ok();
    return ReadTexture(path, model, images, index, place + " " + what, out);
  };
  SkinnedMesh::Texture base;
  MOCAP_RETURN_IF_ERROR(read(pbr.baseColorTexture.index, pbr.baseColorTexture.texCoord, "base colour", &base));
  mesh->base_color_image = std::move(base.image);
  mesh->base_color_mime = std::move(base.mime);
  base.image.clear();
  base.mime.clear();
  mesh->base_color_sampler = std::move(base);
  MOCAP_RETURN_IF_ERROR(read(pbr.metallicRoughnessTexture.index, pbr.metallicRoughnessTexture.texCoord,
                             "metallic-roughness", &mesh->metallic_roughness));
  MOCAP_RETURN_IF_ERROR(read(m.normalTexture.index, m.normalTexture.texCoord, "normal", &mesh->normal));
  mesh->normal.scale = static_cast<float>(m.normalTexture.scale);
  MOCAP_RETURN_IF_ERROR(read(m.occlusionTexture.index, m.occlusionTexture.texCoord, "occlusion", &mesh->occlusion));
  mesh->occlusion.scale = static_cast<float>(m.occlusionTexture.strength);
  MOCAP_RETURN_IF_ERROR(read(m.emissiveTexture.index, m.emissiveTexture.texCoord, "emissive", &mesh->emissive));
  return Status::Ok();
}

// Morph targets of a primitive: POSITION deltas (required by us when a target
// exists) and NORMAL deltas; names from the mesh's extras.targetNames, weights
// from the mesh's default weights.
Status ReadMorphTargets(const std::string& path, const Model& model, const tinygltf::Mesh& gltf_mesh,
                        const tinygltf::Primitive& prim, const std::string& place, SkinnedMesh* mesh) {
  const size_t n = mesh->positions.size();
  std::vector<std::string> names;
  if (gltf_mesh.extras.Has("targetNames") && gltf_mesh.extras.Get("targetNames").IsArray()) {
    const tinygltf::Value& list = gltf_mesh.extras.Get("targetNames");
    for (size_t i = 0; i < list.ArrayLen(); ++i)
      names.push_back(list.Get(static_cast<int>(i)).IsString() ? list.Get(static_cast<int>(i)).Get<std::string>()
                                                               : std::string());
  }
  for (size_t t = 0; t < prim.targets.size(); ++t) {
    const std::string target_place = place + " morph target " + std::to_string(t);
    SkinnedMesh::MorphTarget target;
    target.name = t < names.size() ? names[t] : "target_" + std::to_string(t);
    auto delta = [&](const char* attribute, std::vector<Eigen::Vector3f>* out) -> Status {
      auto it = prim.targets[t].find(attribute);
      if (it == prim.targets[t].end()) return Status::Ok();
      AccessorData data;
      MOCAP_RETURN_IF_ERROR(ReadAccessor(path, model, it->second, target_place + " " + attribute, TINYGLTF_TYPE_VEC3,
                                         {TINYGLTF_COMPONENT_TYPE_FLOAT}, Ints::kRaw, &data));
      if (data.count != n)
        return FileError(
            path, target_place,
            std::string(attribute) + " has " + std::to_string(data.count) + " elements, POSITION " + std::to_string(n));
      out->resize(n);
      for (size_t v = 0; v < n; ++v) {
        (*out)[v] = Eigen::Vector3d(data.at(v)).cast<float>();
        if (!(*out)[v].allFinite())
          return FileError(path, target_place, std::string(attribute) + " " + std::to_string(v) + " is not finite");
      }
      return Status::Ok();
    };
    MOCAP_RETURN_IF_ERROR(delta("POSITION", &target.position_deltas));
    MOCAP_RETURN_IF_ERROR(delta("NORMAL", &target.normal_deltas));
    if (target.position_deltas.empty()) target.position_deltas.assign(n, Eigen::Vector3f::Zero());
    mesh->morph_targets.push_back(std::move(target));
  }
  if (!prim.targets.empty() && gltf_mesh.weights.size() == prim.targets.size())
    for (double w : gltf_mesh.weights) mesh->morph_weights.push_back(static_cast<float>(w));
  return Status::Ok();
}

Status ReadPrimitive(const std::string& path, const Model& model, const ImageBytes& images,
                     const tinygltf::Primitive& prim, const std::string& place, const std::vector<int>& skin_to_joint,
                     SkinnedMesh* mesh) {
  auto attribute = [&](const char* name) {
    auto it = prim.attributes.find(name);
    return it == prim.attributes.end() ? -1 : it->second;
  };
  if (attribute("POSITION") < 0) return FileError(path, place, "has no POSITION");
  if (attribute("JOINTS_0") < 0 || attribute("WEIGHTS_0") < 0)
    return FileError(path, place, "is on a skinned node but has no JOINTS_0/WEIGHTS_0");
  if (attribute("JOINTS_1") >= 0 || attribute("WEIGHTS_1") >= 0)
    return FileError(path, place, "has more than 4 joint influences per vertex (JOINTS_1), which is not supported");
  const std::initializer_list<int> kFloat = {TINYGLTF_COMPONENT_TYPE_FLOAT};
  const std::initializer_list<int> kUnitInts = {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                                TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT};
  AccessorData positions, normals, uvs, joints, weights, indices;
  MOCAP_RETURN_IF_ERROR(ReadAccessor(path, model, attribute("POSITION"), place + " POSITION", TINYGLTF_TYPE_VEC3,
                                     kFloat, Ints::kRaw, &positions));
  const size_t n = positions.count;
  auto same_count = [&](const AccessorData& a, const char* name) {
    return a.count == n ? Status::Ok()
                        : FileError(path, place,
                                    std::string(name) + " has " + std::to_string(a.count) + " elements, POSITION " +
                                        std::to_string(n));
  };
  if (attribute("NORMAL") >= 0) {
    MOCAP_RETURN_IF_ERROR(ReadAccessor(path, model, attribute("NORMAL"), place + " NORMAL", TINYGLTF_TYPE_VEC3, kFloat,
                                       Ints::kRaw, &normals));
    MOCAP_RETURN_IF_ERROR(same_count(normals, "NORMAL"));
  }
  if (attribute("TEXCOORD_0") >= 0) {
    MOCAP_RETURN_IF_ERROR(ReadAccessor(path, model, attribute("TEXCOORD_0"), place + " TEXCOORD_0", TINYGLTF_TYPE_VEC2,
                                       kUnitInts, Ints::kUnit, &uvs));
    MOCAP_RETURN_IF_ERROR(same_count(uvs, "TEXCOORD_0"));
  }
  MOCAP_RETURN_IF_ERROR(ReadAccessor(path, model, attribute("JOINTS_0"), place + " JOINTS_0", TINYGLTF_TYPE_VEC4,
                                     {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
                                     Ints::kRaw, &joints));
  MOCAP_RETURN_IF_ERROR(same_count(joints, "JOINTS_0"));
  MOCAP_RETURN_IF_ERROR(ReadAccessor(path, model, attribute("WEIGHTS_0"), place + " WEIGHTS_0", TINYGLTF_TYPE_VEC4,
                                     kUnitInts, Ints::kUnit, &weights));
  MOCAP_RETURN_IF_ERROR(same_count(weights, "WEIGHTS_0"));

  mesh->positions.resize(n);
  for (size_t v = 0; v < n; ++v) {
    mesh->positions[v] = Eigen::Vector3d(positions.at(v)).cast<float>();
    if (!mesh->positions[v].allFinite())
      return FileError(path, place, "POSITION " + std::to_string(v) + " is not finite");
  }
  if (normals.count) {
    mesh->normals.resize(n);
    for (size_t v = 0; v < n; ++v) mesh->normals[v] = Eigen::Vector3d(normals.at(v)).cast<float>();
  }
  if (attribute("TANGENT") >= 0) {
    AccessorData tangents;
    MOCAP_RETURN_IF_ERROR(ReadAccessor(path, model, attribute("TANGENT"), place + " TANGENT", TINYGLTF_TYPE_VEC4,
                                       kFloat, Ints::kRaw, &tangents));
    MOCAP_RETURN_IF_ERROR(same_count(tangents, "TANGENT"));
    mesh->tangents.resize(n);
    for (size_t v = 0; v < n; ++v) mesh->tangents[v] = Eigen::Vector4d(tangents.at(v)).cast<float>();
  }
  if (uvs.count) {
    mesh->texcoords.resize(n);
    for (size_t v = 0; v < n; ++v) mesh->texcoords[v] = Eigen::Vector2d(uvs.at(v)).cast<float>();
  }
  mesh->joints.resize(n);
  mesh->weights.resize(n);
  for (size_t v = 0; v < n; ++v) {
    double sum = 0;
    for (int k = 0; k < 4; ++k) {
      const double w = weights.at(v)[k];
      if (!(w >= 0) || !std::isfinite(w))
        return FileError(path, place, "vertex " + std::to_string(v) + " has weight " + Num(w));
      const size_t j = static_cast<size_t>(joints.at(v)[k]);
      if (w > 0 && j >= skin_to_joint.size())
        return FileError(path, place,
                         "vertex " + std::to_string(v) + " names skin joint " + std::to_string(j) + " of " +
                             std::to_string(skin_to_joint.size()));
      mesh->joints[v][k] = w > 0 ? static_cast<uint16_t>(skin_to_joint[j]) : 0;
      mesh->weights[v][k] = static_cast<float>(w);
      sum += w;
    }
    if (sum > 0) {
      for (int k = 0; k < 4; ++k) mesh->weights[v][k] = static_cast<float>(weights.at(v)[k] / sum);
    } else {
      mesh->weights[v] = {1, 0, 0, 0};  // an unweighted vertex follows the root
      mesh->joints[v] = {0, 0, 0, 0};
    }
  }
  if (prim.indices >= 0) {
    MOCAP_RETURN_IF_ERROR(ReadAccessor(path, model, prim.indices, place + " indices", TINYGLTF_TYPE_SCALAR,
                                       {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                        TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT},
                                       Ints::kRaw, &indices));
    mesh->indices.resize(indices.count);
    for (size_t i = 0; i < indices.count; ++i) {
      if (indices.values[i] >= static_cast<double>(n))
        return FileError(path, place,
                         "index " + std::to_string(i) + " is " + Num(indices.values[i]) + ", but there are " +
                             std::to_string(n) + " vertices");
      mesh->indices[i] = static_cast<uint32_t>(indices.values[i]);
    }
  } else {
    mesh->indices.resize(n);
    for (size_t i = 0; i < n; ++i) mesh->indices[i] = static_cast<uint32_t>(i);
  }
  if (mesh->indices.size() % 3 != 0)
    return FileError(path, place, std::to_string(mesh->indices.size()) + " indices do not make whole triangles");
  return ReadMaterial(path, model, images, prim.material, mesh);
}

// glTF leaves the space of the vertices to the inverse bind matrices, and many
// exporters bind in the mesh node's own space (CesiumMan's mesh sits below the
// Z-up "Armature" matrices). When every skin joint's rest world transform times
// its inverse bind matrix is one transform C, the rest pose is the bind pose
// seen through C: moving the vertices by C and the inverse bind matrices by C^-1
// skins every pose to the same place, and puts the mesh in the world at rest
// (world_from_joint * inverse_bind = identity), as SkinnedMesh promises.
bool CommonBindTransform(const Skeleton& skeleton, const std::vector<Eigen::Matrix4d>& inverse_bind,
                         const std::vector<char>& in_skin, Eigen::Matrix4d* c) {
  std::vector<Rigid3d> world_from_joint;
  RestPose(skeleton, &world_from_joint);
  bool found = false;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    if (!in_skin[j]) continue;
    const Eigen::Matrix4d cj = world_from_joint[j].Matrix() * inverse_bind[j];
    if (!found) {
      *c = cj;
      found = true;
    } else if ((cj - *c).cwiseAbs().maxCoeff() > 1e-4) {
      return false;  // rest pose is not the bind pose: leave the mesh in its bind space
    }
  }
  // Within float noise of identity the mesh already is in the world: leave its bytes alone.
  return found && (*c - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff() > 1e-5 &&
         std::abs(c->topLeftCorner<3, 3>().determinant()) > 1e-12;
}

void MoveMesh(const Eigen::Matrix4d& c, SkinnedMesh* mesh) {
  const Eigen::Matrix3d normal_from_bind = c.topLeftCorner<3, 3>().inverse().transpose();
  for (Eigen::Vector3f& p : mesh->positions)
    p = (c.topLeftCorner<3, 3>() * p.cast<double>() + c.topRightCorner<3, 1>()).cast<float>();
  for (Eigen::Vector3f& n : mesh->normals) {
    const Eigen::Vector3d m = normal_from_bind * n.cast<double>();
    if (m.norm() > 0) n = m.normalized().cast<float>();
  }
  // Tangents lie in the surface: the linear part moves them (the sign stays).
  for (Eigen::Vector4f& t : mesh->tangents) {
    const Eigen::Vector3d m = c.topLeftCorner<3, 3>() * t.head<3>().cast<double>();
    if (m.norm() > 0) t.head<3>() = m.normalized().cast<float>();
  }
  // Deltas are directions: the linear part moves them (normals' by the normal matrix).
  for (SkinnedMesh::MorphTarget& t : mesh->morph_targets) {
    for (Eigen::Vector3f& d : t.position_deltas) d = (c.topLeftCorner<3, 3>() * d.cast<double>()).cast<float>();
    for (Eigen::Vector3f& d : t.normal_deltas) d = (normal_from_bind * d.cast<double>()).cast<float>();
  }
  const Eigen::Matrix4d c_inverse = c.inverse();
  for (Eigen::Matrix4d& m : mesh->inverse_bind) m = m * c_inverse;
}

}  // namespace

// ---------------------------------------------------------------------------
// Reading

Status ReadGltf(const std::string& path, Animation* out, GltfInfo* info, const GltfReadOptions& options) {
  if (!(options.frame_rate >= 0) || !std::isfinite(options.frame_rate))
    return FileError(path, "", "frame rate option must be 0 or positive, got " + Num(options.frame_rate));
  Model model;
  ImageBytes images;
  MOCAP_RETURN_IF_ERROR(LoadModel(path, &model, &images));
  const int num_nodes = static_cast<int>(model.nodes.size());

  GltfInfo summary;
  summary.generator = model.asset.generator;
  summary.num_nodes = num_nodes;
  summary.num_meshes = static_cast<int>(model.meshes.size());
  summary.num_skins = static_cast<int>(model.skins.size());
  summary.num_animations = static_cast<int>(model.animations.size());

  AnimationChannels anim;
  if (!model.animations.empty()) {
    if (options.animation < 0 || options.animation >= summary.num_animations)
      return FileError(path, "",
                       "animation " + std::to_string(options.animation) + " requested, the file has " +
                           std::to_string(summary.num_animations));
    MOCAP_RETURN_IF_ERROR(ReadChannels(path, model, options.animation, &anim));
  } else if (options.animation != 0) {
    return FileError(path, "", "animation " + std::to_string(options.animation) + " requested, the file has none");
  }
  summary.num_channels = anim.num_channels;
  summary.num_keys = anim.num_keys;
  summary.interpolations = anim.interpolations;

  std::vector<int> parent;
  MOCAP_RETURN_IF_ERROR(BuildParents(path, model, &parent));
  std::vector<char> animated(num_nodes, 0);
  for (const Channel& c : anim.channels) animated[c.node] = 1;
  SkeletonPlan plan;
  MOCAP_RETURN_IF_ERROR(PlanSkeleton(path, model, parent, animated, &plan));
  const int num_joints = static_cast<int>(plan.nodes.size());

  // The first channel per (node, path) drives it.
  std::vector<int> joint_of_node(num_nodes, -1);
  for (int j = 0; j < num_joints; ++j) joint_of_node[plan.nodes[j]] = j;
  std::vector<std::array<const Channel*, 3>> driver(num_joints, {nullptr, nullptr, nullptr});
  std::vector<const Channel*> used;
  for (const Channel& c : anim.channels) {
    const int j = joint_of_node[c.node];
    if (j < 0) continue;
    const Channel*& slot = driver[j][static_cast<int>(c.target)];
    if (slot == nullptr) {
      slot = &c;
      used.push_back(&c);
    }
  }

  // Rest transforms, and the uniform scale of every joint. A rigid skeleton
  // carries uniform scale by multiplying the translations below it (and the
  // inverse bind matrices): a similarity chain has the same joint positions.
  std::vector<Trs> rest(num_joints);
  std::vector<double> scale(num_joints, 1.0);
  std::vector<char> is_leaf(num_joints, 1);
  for (int p : plan.parents)
    if (p >= 0) is_leaf[p] = 0;
  for (int j = 0; j < num_joints; ++j) {
    const int node = plan.nodes[j];
    MOCAP_RETURN_IF_ERROR(NodeRest(path, model, node, &rest[j]));
    if (const Channel* c = driver[j][static_cast<int>(TargetPath::kScale)]) {
      double first = 0;
      for (size_t k = 0; k < c->times.size(); ++k) {
        const Eigen::Vector3d s(c->Value(k));
        double u = 0;
        if (!UniformScale(s, &u))
          return FileError(path, c->place,
                           "key " + std::to_string(k) + " is a non-uniform scale " + VecText(s) +
                               ", which a rigid skeleton cannot represent");
        if (k == 0) first = u;
        if (std::abs(u - first) > kScaleTolerance * first)
          return FileError(path, c->place,
                           "the scale changes over time (from " + Num(first) + " to " + Num(u) +
                               "), which a rigid skeleton cannot represent");
      }
      scale[j] = first;
      // A rig read for its rest pose keeps its nodes' own scale where that is
      // uniform (a constant channel of 1 over a node scaled 0.01 would make it 100x).
      double rest_scale = 0;
      if (options.skeleton_from_rest && UniformScale(rest[j].s, &rest_scale)) scale[j] = rest_scale;
    } else if (!UniformScale(rest[j].s, &scale[j])) {
      // A non-skin leaf's scale moves nothing we keep.
      if (!is_leaf[j] || plan.in_skin[j])
        return FileError(
            path, NodeLabel(model, node),
            "non-uniform scale " + VecText(rest[j].s) + " is not supported: a rigid skeleton cannot represent it");
      scale[j] = 1.0;
    }
  }
  // world_from_root_parent, a similarity (rotation, translation, uniform scale).
  Eigen::Quaterniond base_r = Eigen::Quaterniond::Identity();
  Eigen::Vector3d base_t = Eigen::Vector3d::Zero();
  double base_s = 1.0;
  for (int a : plan.ancestors) {
    Trs trs;
    MOCAP_RETURN_IF_ERROR(NodeRest(path, model, a, &trs));
    double s = 0;
    if (!UniformScale(trs.s, &s))
      return FileError(path, NodeLabel(model, a),
                       "non-uniform scale " + VecText(trs.s) + " above the skeleton root is not supported");
    base_t += base_s * (base_r * trs.t);
    base_r = base_r * trs.r;
    base_s *= s;
  }
  // scale_above[j]: accumulated scale of joint j's parent frame.
  std::vector<double> scale_above(num_joints, base_s), world_scale(num_joints, 1.0);
  for (int j = 0; j < num_joints; ++j) {
    const int p = plan.parents[j];
    scale_above[j] = p < 0 ? base_s : world_scale[p];
    world_scale[j] = scale_above[j] * scale[j];
  }
  // The baked local transform of joint j given its glTF local rotation and translation.
  auto bake = [&](int j, const Eigen::Quaterniond& r, const Eigen::Vector3d& t, Eigen::Quaterniond* r_out,
                  Eigen::Vector3d* t_out) {
    if (j == 0) {
      *r_out = Canonical((base_r * r).normalized());
      *t_out = base_t + base_r * (base_s * t);
    } else {
      *r_out = Canonical(r.normalized());
      *t_out = scale_above[j] * t;
    }
  };

  Animation result;
  result.name = !model.animations.empty() && !model.animations[options.animation].name.empty()
                    ? model.animations[options.animation].name
                    : std::filesystem::path(path).stem().string();
  result.source_units = "m";
  result.units_guessed = false;
  const std::vector<std::string> names = JointNames(model, plan.nodes);
  for (int j = 0; j < num_joints; ++j) {
    Joint joint;
    joint.name = names[j];
    joint.parent = plan.parents[j];
    bake(j, rest[j].r, rest[j].t, &joint.rest_rotation, &joint.rest_translation);
    const bool moves = driver[j][0] != nullptr || driver[j][1] != nullptr;
    if (j == 0) {
      joint.type = JointType::kFree;
    } else if (moves || (plan.in_skin[j] && (!is_leaf[j] || used.empty()))) {
      joint.type = JointType::kBall;
    } else {
      joint.type = JointType::kFixed;  // end points and in-between nodes nothing animates
    }
    result.skeleton.joints.push_back(std::move(joint));
  }

  // Frame times: frame 0 at the first key; spacing from the user or from the keys.
  double start = 0, end = 0;
  int most_keys = 0;
  const Channel* densest = nullptr;
  for (size_t i = 0; i < used.size(); ++i) {
    start = i == 0 ? used[i]->times.front() : std::min(start, used[i]->times.front());
    end = i == 0 ? used[i]->times.back() : std::max(end, used[i]->times.back());
    if (static_cast<int>(used[i]->times.size()) > most_keys) {
      most_keys = static_cast<int>(used[i]->times.size());
      densest = used[i];
    }
  }
  double rate = options.frame_rate;
  const bool rate_from_keys = rate <= 0;
  if (rate_from_keys) {
    rate = kDefaultFrameRate;
    if (densest != nullptr && most_keys >= 2 && densest->times.back() > densest->times.front()) {
      rate = (most_keys - 1) / (densest->times.back() - densest->times.front());
      // Key times are float32 (each within 6e-8 of its value, relative): snap to a
      // whole rate they were clearly made from, but keep a rate that float32 keys
      // do tell apart from it (CMU's 120.00048 Hz differs from 120 by 4e-6).
      if (std::abs(rate - std::round(rate)) < 1e-6 * rate) rate = std::round(rate);
    }
  }
  const double frames_exact = (end - start) * rate;
  if (!std::isfinite(frames_exact) ||
      (frames_exact + 1) * std::max(num_joints, 1) > static_cast<double>(kMaxMotionValues))
    return FileError(path, "animation " + std::to_string(options.animation),
                     "spans " + Num(end - start) + " s at " + Num(rate) + " Hz for " + std::to_string(num_joints) +
                         " joints: too many frames");
  // Key times are float32 (7 digits): a frame within 5% of a frame spacing of
  // the last key still counts; at the keys' own spacing the count is whole.
  const int num_frames =
      static_cast<int>(rate_from_keys ? std::round(frames_exact) : std::floor(frames_exact + 0.05)) + 1;
  summary.start_time = start;
  summary.joint_nodes = plan.nodes;
  summary.translation_scale = scale_above;
  summary.root_parent_rotation = base_r;
  summary.root_parent_translation = base_t;
  summary.root_parent_scale = base_s;
  summary.end_time = end;

  result.motion.InitRest(result.skeleton, num_frames, rate);
  for (int f = 0; f < num_frames; ++f) {
    const double t = std::min(start + f / rate, end);
    for (int j = 0; j < num_joints; ++j) {
      Eigen::Quaterniond r = rest[j].r;
      Eigen::Vector3d tr = rest[j].t;
      if (const Channel* c = driver[j][static_cast<int>(TargetPath::kTranslation)]) tr = c->Sample(t).head<3>();
      if (const Channel* c = driver[j][static_cast<int>(TargetPath::kRotation)]) {
        const Eigen::Vector4d q = c->Sample(t);
        r = Eigen::Quaterniond(q[3], q[0], q[1], q[2]);
      }
      bake(j, r, tr, &result.motion.rotation(f, j), &result.motion.translation(f, j));
    }
  }

  // Skinned meshes: every skinned mesh node of the scene (their skins' joints
  // are all in the skeleton, PlanSkeleton).
  if (!plan.skins.empty()) {
    if (num_joints > 65536)
      return FileError(path, "skin " + std::to_string(plan.skins.front()),
                       std::to_string(num_joints) + " joints: more than 16-bit joint indices hold");
    struct SkinData {
      std::vector<int> skin_to_joint;
      std::vector<Eigen::Matrix4d> inverse_bind;  // per skeleton joint
      bool move = false;
      Eigen::Matrix4d bind_to_world = Eigen::Matrix4d::Identity();
    };
    std::map<int, SkinData> skins;
    auto skin_data = [&](int index, SkinData* data) -> Status {
      const tinygltf::Skin& skin = model.skins[index];
      const std::string skin_place = "skin " + std::to_string(index);
      data->skin_to_joint.resize(skin.joints.size());
      for (size_t k = 0; k < skin.joints.size(); ++k) data->skin_to_joint[k] = joint_of_node[skin.joints[k]];
      // joint_from_bind per skeleton joint, with the joint's world scale moved in:
      // glTF's world_from_joint = rigid * Scale(s), ours is the rigid part.
      data->inverse_bind.assign(num_joints, Eigen::Matrix4d::Identity());
      AccessorData ibm;
      if (skin.inverseBindMatrices >= 0) {
        MOCAP_RETURN_IF_ERROR(ReadAccessor(path, model, skin.inverseBindMatrices, skin_place + " inverseBindMatrices",
                                           TINYGLTF_TYPE_MAT4, {TINYGLTF_COMPONENT_TYPE_FLOAT}, Ints::kRaw, &ibm));
        if (ibm.count < skin.joints.size())
          return FileError(path, skin_place,
                           std::to_string(ibm.count) + " inverse bind matrices for " +
                               std::to_string(skin.joints.size()) + " joints");
      }
      for (size_t k = 0; k < skin.joints.size(); ++k) {
        Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
        if (ibm.count) m = Eigen::Map<const Eigen::Matrix4d>(ibm.at(k));  // column-major, as glTF
        if (!m.allFinite())
          return FileError(path, skin_place, "inverse bind matrix " + std::to_string(k) + " is not finite");
        m.topRows<3>() *= world_scale[data->skin_to_joint[k]];
        data->inverse_bind[data->skin_to_joint[k]] = m;
      }
      std::vector<char> member(num_joints, 0);
      for (int j : data->skin_to_joint) member[j] = 1;
      data->move = CommonBindTransform(result.skeleton, data->inverse_bind, member, &data->bind_to_world);
      return Status::Ok();
    };
    for (int ni = 0; ni < num_nodes; ++ni) {
      const tinygltf::Node& node = model.nodes[ni];
      if (node.mesh < 0 || node.skin < 0) continue;
      if (node.skin >= static_cast<int>(model.skins.size()))
        return FileError(path, NodeLabel(model, ni), "skin " + std::to_string(node.skin) + " does not exist");
      if (!plan.in_scene[ni] || !std::binary_search(plan.skins.begin(), plan.skins.end(), node.skin)) continue;
      if (node.mesh >= static_cast<int>(model.meshes.size()))
        return FileError(path, NodeLabel(model, ni), "mesh " + std::to_string(node.mesh) + " does not exist");
      auto found = skins.find(node.skin);
      if (found == skins.end()) {
        SkinData data;
        MOCAP_RETURN_IF_ERROR(skin_data(node.skin, &data));
        found = skins.emplace(node.skin, std::move(data)).first;
      }
      const SkinData& skin = found->second;
      const tinygltf::Mesh& mesh = model.meshes[node.mesh];
      const std::string mesh_name = mesh.name.empty() ? "mesh_" + std::to_string(node.mesh) : mesh.name;
      for (size_t p = 0; p < mesh.primitives.size(); ++p) {
        const tinygltf::Primitive& prim = mesh.primitives[p];
        if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) continue;  // points, lines, strips
        SkinnedMesh out_mesh;
        out_mesh.name = mesh.primitives.size() > 1 ? mesh_name + "_" + std::to_string(p) : mesh_name;
        const std::string place =
            "mesh " + std::to_string(node.mesh) + " '" + mesh_name + "', primitive " + std::to_string(p);
        MOCAP_RETURN_IF_ERROR(ReadPrimitive(path, model, images, prim, place, skin.skin_to_joint, &out_mesh));
        MOCAP_RETURN_IF_ERROR(ReadMorphTargets(path, model, mesh, prim, place, &out_mesh));
        out_mesh.inverse_bind = skin.inverse_bind;
        if (skin.move) MoveMesh(skin.bind_to_world, &out_mesh);
        result.meshes.push_back(std::move(out_mesh));
      }
    }
  }

  // A leaf joint that moves vertices is a joint, not an end site, even where the
  // animation has no keys for it (exporters drop constant channels).
  for (const SkinnedMesh& mesh : result.meshes)
    for (int v = 0; v < mesh.num_vertices(); ++v)
      for (int k = 0; k < 4; ++k) {
        Joint& joint = result.skeleton.joints[mesh.joints[v][k]];
        if (mesh.weights[v][k] > 0 && joint.type == JointType::kFixed) joint.type = JointType::kBall;
      }

  if (Status s = result.Validate(); !s.ok()) return FileError(path, "", s.message());
  *out = std::move(result);
  if (info != nullptr) *info = std::move(summary);
  return Status::Ok();
}

// ---------------------------------------------------------------------------
// Writing

namespace {

// Appends typed arrays to buffer 0, one 4-byte-aligned bufferView per accessor.
class ModelBuilder {
 public:
  explicit ModelBuilder(Model* model) : model_(model) { model_->buffers.resize(1); }

  int AddView(const void* data, size_t bytes, int target) {
    std::vector<unsigned char>& buffer = model_->buffers[0].data;
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = buffer.size();
    view.byteLength = bytes;
    view.target = target;
    const auto* p = static_cast<const unsigned char*>(data);
    buffer.insert(buffer.end(), p, p + bytes);
    buffer.resize((buffer.size() + 3) / 4 * 4, 0);
    model_->bufferViews.push_back(view);
    return static_cast<int>(model_->bufferViews.size()) - 1;
  }

  template <typename T>
  int AddAccessor(const std::vector<T>& values, int components, int component_type, int type, int target,
                  bool min_max = false) {
    tinygltf::Accessor acc;
    acc.bufferView = AddView(values.data(), values.size() * sizeof(T), target);
    acc.componentType = component_type;
    acc.type = type;
    acc.count = values.size() / components;
    if (min_max) {
      acc.minValues.assign(components, std::numeric_limits<double>::infinity());
      acc.maxValues.assign(components, -std::numeric_limits<double>::infinity());
      for (size_t i = 0; i < values.size(); ++i) {
        const int c = static_cast<int>(i % components);
        acc.minValues[c] = std::min(acc.minValues[c], static_cast<double>(values[i]));
        acc.maxValues[c] = std::max(acc.maxValues[c], static_cast<double>(values[i]));
      }
    }
    model_->accessors.push_back(acc);
    return static_cast<int>(model_->accessors.size()) - 1;
  }

 private:
  Model* model_;
};

// Serialises `model` (GLB when binary, else pretty-printed JSON) and writes it
// to `path` atomically; tinygltf's exceptions become the file's error.
Status SerialiseModel(Model& model, bool binary, const std::string& path) {
  std::ostringstream stream;
  bool ok = false;
  try {
    tinygltf::TinyGLTF writer;
    ok = writer.WriteGltfSceneToStream(&model, stream, /*prettyPrint=*/!binary, binary);
  } catch (const std::exception& e) {
    return FileError(path, "writing glTF", e.what());
  } catch (...) {
    return FileError(path, "writing glTF", "unknown exception in tinygltf");
  }
  if (!ok || !stream) return FileError(path, "writing glTF", "tinygltf could not serialise the model");
  return WriteFileAtomic(path, stream.str());
}

// One glTF animation being written: a key per frame at t = frame / rate (one
// shared time accessor), LINEAR channels added one at a time.
class AnimationWriter {
 public:
  AnimationWriter(ModelBuilder* builder, const std::string& name, int frames, double rate) : builder_(builder) {
    animation_.name = name;
    std::vector<float> times(frames);
    for (int f = 0; f < frames; ++f) times[f] = static_cast<float>(f / rate);
    input_ = builder_->AddAccessor(times, 1, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, 0, true);
  }
  // `values`: a VEC3 (translation) or VEC4 (rotation) per frame.
  void Add(int node, const char* path, const std::vector<float>& values, int components) {
    tinygltf::AnimationSampler sampler;
    sampler.input = input_;
    sampler.output = builder_->AddAccessor(values, components, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                           components == 4 ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3, 0);
    sampler.interpolation = "LINEAR";
    animation_.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = static_cast<int>(animation_.samplers.size()) - 1;
    channel.target_node = node;
    channel.target_path = path;
    animation_.channels.push_back(channel);
  }
  const tinygltf::Animation& animation() const { return animation_; }

 private:
  ModelBuilder* builder_;
  tinygltf::Animation animation_;
  int input_ = -1;
};

// Weights as float32 that sum to 1 as closely as float allows (the validator
// checks the sum), with duplicate joints merged and zero-weight slots on joint 0.
void CleanInfluences(const std::array<uint16_t, 4>& joints_in, const std::array<float, 4>& weights_in,
                     std::array<uint16_t, 4>* joints_out, std::array<float, 4>* weights_out) {
  std::array<uint16_t, 4> j{0, 0, 0, 0};
  std::array<double, 4> w{0, 0, 0, 0};
  int used = 0;
  for (int k = 0; k < 4; ++k) {
    if (!(weights_in[k] > 0)) continue;
    int slot = 0;
    while (slot < used && j[slot] != joints_in[k]) ++slot;
    if (slot == used) j[used++] = joints_in[k];
    w[slot] += weights_in[k];
  }
  double sum = 0;
  for (double x : w) sum += x;
  if (used == 0 || !(sum > 0)) {
    *joints_out = {0, 0, 0, 0};
    *weights_out = {1, 0, 0, 0};
    return;
  }
  int largest = 0;
  for (int k = 0; k < used; ++k)
    if (w[k] > w[largest]) largest = k;
  float rest = 1.0f;
  for (int k = 0; k < 4; ++k) {
    (*weights_out)[k] = k < used ? static_cast<float>(w[k] / sum) : 0.0f;
    if (k != largest) rest -= (*weights_out)[k];
  }
  (*weights_out)[largest] = rest;
  *joints_out = j;
}

// Images, samplers and textures, each written once however many meshes use it.
class TextureWriter {
 public:
  TextureWriter(ModelBuilder* builder, Model* model) : builder_(builder), model_(model) {}

  // The texture index of `texture`, or -1 when it has no PNG/JPEG image.
  int Add(const SkinnedMesh::Texture& texture) {
    if (texture.image.empty() || (texture.mime != "image/png" && texture.mime != "image/jpeg")) return -1;
    auto [image_it, new_image] = images_.try_emplace(texture.image, static_cast<int>(model_->images.size()));
    if (new_image) {
      tinygltf::Image image;
      image.mimeType = texture.mime;
      image.bufferView = builder_->AddView(texture.image.data(), texture.image.size(), 0);
      model_->images.push_back(image);
    }
    // Filters default to linear (mipmapped) as our writer always wrote them.
    const std::array<int, 4> key = {
        texture.mag_filter < 0 ? TINYGLTF_TEXTURE_FILTER_LINEAR : texture.mag_filter,
        texture.min_filter < 0 ? TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR : texture.min_filter, texture.wrap_s,
        texture.wrap_t};
    auto [sampler_it, new_sampler] = samplers_.try_emplace(key, static_cast<int>(model_->samplers.size()));
    if (new_sampler) {
      tinygltf::Sampler sampler;
      sampler.magFilter = key[0];
      sampler.minFilter = key[1];
      sampler.wrapS = key[2];
      sampler.wrapT = key[3];
      model_->samplers.push_back(sampler);
    }
    auto [texture_it, new_texture] =
        textures_.try_emplace({image_it->second, sampler_it->second}, static_cast<int>(model_->textures.size()));
    if (new_texture) {
      tinygltf::Texture out;
      out.source = image_it->second;
      out.sampler = sampler_it->second;
      model_->textures.push_back(out);
    }
    return texture_it->second;
  }

 private:
  ModelBuilder* builder_;
  Model* model_;
  std::map<std::vector<unsigned char>, int> images_;
  std::map<std::array<int, 4>, int> samplers_;
  std::map<std::pair<int, int>, int> textures_;
};

// skin_matrices: the float inverse bind matrices of each skin written so far.
void AddMesh(const SkinnedMesh& mesh, int num_joints, ModelBuilder* builder, TextureWriter* textures, Model* model,
             std::vector<std::vector<float>>* skin_matrices) {
  const size_t n = mesh.positions.size();
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  std::vector<float> positions(3 * n);
  for (size_t v = 0; v < n; ++v)
    for (int c = 0; c < 3; ++c) positions[3 * v + c] = mesh.positions[v][c];
  prim.attributes["POSITION"] = builder->AddAccessor(positions, 3, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                                                     TINYGLTF_TARGET_ARRAY_BUFFER, true);
  if (!mesh.normals.empty()) {
    // glTF requires unit normals; a degenerate one becomes +Y.
    std::vector<float> normals(3 * n);
    for (size_t v = 0; v < n; ++v) {
      Eigen::Vector3f u = mesh.normals[v];
      u = u.allFinite() && u.norm() > 1e-12f ? Eigen::Vector3f(u.normalized()) : Eigen::Vector3f::UnitY();
      for (int c = 0; c < 3; ++c) normals[3 * v + c] = u[c];
    }
    prim.attributes["NORMAL"] = builder->AddAccessor(normals, 3, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                                                     TINYGLTF_TARGET_ARRAY_BUFFER);
  }
  if (!mesh.tangents.empty() && !mesh.normals.empty()) {
    // Unit xyz (the validator checks it), w exactly +-1.
    std::vector<float> tangents(4 * n);
    for (size_t v = 0; v < n; ++v) {
      Eigen::Vector3f u = mesh.tangents[v].head<3>();
      u = u.allFinite() && u.norm() > 1e-12f ? Eigen::Vector3f(u.normalized()) : Eigen::Vector3f::UnitX();
      for (int c = 0; c < 3; ++c) tangents[4 * v + c] = u[c];
      tangents[4 * v + 3] = mesh.tangents[v][3] < 0 ? -1.0f : 1.0f;
    }
    prim.attributes["TANGENT"] = builder->AddAccessor(tangents, 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4,
                                                      TINYGLTF_TARGET_ARRAY_BUFFER);
  }
  if (!mesh.texcoords.empty()) {
    std::vector<float> uvs(2 * n);
    for (size_t v = 0; v < n; ++v)
      for (int c = 0; c < 2; ++c) uvs[2 * v + c] = mesh.texcoords[v][c];
    prim.attributes["TEXCOORD_0"] =
        builder->AddAccessor(uvs, 2, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, TINYGLTF_TARGET_ARRAY_BUFFER);
  }
  std::vector<uint16_t> joints(4 * n);
  std::vector<float> weights(4 * n);
  for (size_t v = 0; v < n; ++v) {
    std::array<uint16_t, 4> j;
    std::array<float, 4> w;
    CleanInfluences(mesh.joints[v], mesh.weights[v], &j, &w);
    for (int k = 0; k < 4; ++k) {
      joints[4 * v + k] = j[k];
      weights[4 * v + k] = w[k];
    }
  }
  prim.attributes["JOINTS_0"] = builder->AddAccessor(joints, 4, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                                     TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
  prim.attributes["WEIGHTS_0"] =
      builder->AddAccessor(weights, 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
  prim.indices = builder->AddAccessor(mesh.indices, 1, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                                      TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);

  tinygltf::Material material;
  material.name = mesh.material_name.empty() ? mesh.name : mesh.material_name;
  material.pbrMetallicRoughness.baseColorFactor.assign(mesh.base_color_factor.begin(), mesh.base_color_factor.end());
  material.pbrMetallicRoughness.metallicFactor = mesh.metallic_factor;
  material.pbrMetallicRoughness.roughnessFactor = mesh.roughness_factor;
  if (mesh.emissive_factor != std::array<float, 3>{0, 0, 0})
    material.emissiveFactor.assign(mesh.emissive_factor.begin(), mesh.emissive_factor.end());
  material.alphaMode = mesh.alpha_mode.empty() ? "OPAQUE" : mesh.alpha_mode;
  material.alphaCutoff = mesh.alpha_cutoff;
  material.doubleSided = mesh.double_sided;
  SkinnedMesh::Texture base = mesh.base_color_sampler;
  base.image = mesh.base_color_image;
  base.mime = mesh.base_color_mime;
  material.pbrMetallicRoughness.baseColorTexture.index = textures->Add(base);
  material.pbrMetallicRoughness.metallicRoughnessTexture.index = textures->Add(mesh.metallic_roughness);
  material.normalTexture.index = textures->Add(mesh.normal);
  if (material.normalTexture.index >= 0) material.normalTexture.scale = mesh.normal.scale;
  material.occlusionTexture.index = textures->Add(mesh.occlusion);
  if (material.occlusionTexture.index >= 0) material.occlusionTexture.strength = mesh.occlusion.scale;
  material.emissiveTexture.index = textures->Add(mesh.emissive);
  model->materials.push_back(material);
  prim.material = static_cast<int>(model->materials.size()) - 1;

  // Morph targets: deltas as float32; POSITION with min/max (the validator asks for them).
  for (const SkinnedMesh::MorphTarget& t : mesh.morph_targets) {
    std::map<std::string, int> target;
    std::vector<float> deltas(3 * n);
    for (size_t v = 0; v < n; ++v)
      for (int c = 0; c < 3; ++c) deltas[3 * v + c] = t.position_deltas[v][c];
    target["POSITION"] = builder->AddAccessor(deltas, 3, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                                              TINYGLTF_TARGET_ARRAY_BUFFER, true);
    if (!t.normal_deltas.empty() && !mesh.normals.empty()) {
      for (size_t v = 0; v < n; ++v)
        for (int c = 0; c < 3; ++c) deltas[3 * v + c] = t.normal_deltas[v][c];
      target["NORMAL"] = builder->AddAccessor(deltas, 3, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                                              TINYGLTF_TARGET_ARRAY_BUFFER);
    }
    prim.targets.push_back(target);
  }

  tinygltf::Mesh out;
  out.name = mesh.name;
  out.primitives.push_back(prim);
  if (!mesh.morph_targets.empty()) {
    out.weights.assign(mesh.morph_targets.size(), 0.0);
    for (size_t t = 0; t < mesh.morph_weights.size() && t < out.weights.size(); ++t)
      out.weights[t] = mesh.morph_weights[t];
    tinygltf::Value::Array names;
    for (const SkinnedMesh::MorphTarget& t : mesh.morph_targets) names.emplace_back(t.name);
    tinygltf::Value::Object extras;
    extras["targetNames"] = tinygltf::Value(names);
    out.extras = tinygltf::Value(extras);
  }
  model->meshes.push_back(out);

  // joint_from_bind as float32, last row exactly 0 0 0 1 (the validator checks it).
  std::vector<float> ibm(16 * num_joints);
  for (int j = 0; j < num_joints; ++j) {
    for (int c = 0; c < 16; ++c) ibm[16 * j + c] = static_cast<float>(mesh.inverse_bind[j](c % 4, c / 4));
    ibm[16 * j + 3] = ibm[16 * j + 7] = ibm[16 * j + 11] = 0.0f;
    ibm[16 * j + 15] = 1.0f;
  }
  // Meshes bound alike share a skin.
  int skin_index = -1;
  for (size_t s = 0; s < skin_matrices->size() && skin_index < 0; ++s)
    if ((*skin_matrices)[s] == ibm) skin_index = static_cast<int>(s);
  if (skin_index < 0) {
    tinygltf::Skin skin;
    skin.name = mesh.name;
    skin.skeleton = 0;
    for (int j = 0; j < num_joints; ++j) skin.joints.push_back(j);  // skin joint index == skeleton index
    skin.inverseBindMatrices = builder->AddAccessor(ibm, 16, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 0);
    model->skins.push_back(skin);
    skin_matrices->push_back(ibm);
    skin_index = static_cast<int>(model->skins.size()) - 1;
  }

  // A skinned mesh node sits at the top level with no transform: glTF ignores both.
  tinygltf::Node node;
  node.name = mesh.name;
  node.mesh = static_cast<int>(model->meshes.size()) - 1;
  node.skin = skin_index;
  model->nodes.push_back(node);
  model->scenes[0].nodes.push_back(static_cast<int>(model->nodes.size()) - 1);
}

}  // namespace

Status WriteGltf(const std::string& path, const Animation& animation, const GltfWriteOptions& options) {
  if (Status s = animation.Validate(); !s.ok()) return FileError(path, "cannot write", s.message());
  const Skeleton& skeleton = animation.skeleton;
  const Motion& motion = animation.motion;
  const int num_joints = skeleton.num_joints();
  if (!animation.meshes.empty() && num_joints > 65536)
    return FileError(path, "cannot write", std::to_string(num_joints) + " joints: more than 16-bit joint indices hold");

  Model model;
  model.asset.version = "2.0";
  model.asset.generator = "mocap";
  ModelBuilder builder(&model);
  model.scenes.resize(1);
  model.defaultScene = 0;

  // Joints: node j is joint j.
  for (int j = 0; j < num_joints; ++j) {
    const Joint& joint = skeleton.joints[j];
    tinygltf::Node node;
    node.name = joint.name;
    if (joint.rest_translation != Eigen::Vector3d::Zero())
      node.translation = {joint.rest_translation.x(), joint.rest_translation.y(), joint.rest_translation.z()};
    const Eigen::Quaterniond r = Canonical(joint.rest_rotation.normalized());
    if (r.coeffs() != Eigen::Quaterniond::Identity().coeffs()) node.rotation = {r.x(), r.y(), r.z(), r.w()};
    model.nodes.push_back(node);
    if (joint.parent >= 0) model.nodes[joint.parent].children.push_back(j);
  }
  model.scenes[0].nodes.push_back(0);

  // One animation, LINEAR, a key per frame at t = frame / rate.
  if (motion.num_frames > 0) {
    const int frames = motion.num_frames;
    AnimationWriter anim(&builder, animation.name, frames, motion.frame_rate);
    for (int j = 0; j < num_joints; ++j) {
      // Consecutive keys on the same hemisphere, so no player takes the long way round.
      std::vector<float> rotations(4 * frames);
      Eigen::Quaterniond previous = Eigen::Quaterniond::Identity();
      for (int f = 0; f < frames; ++f) {
        Eigen::Quaterniond q = motion.rotation(f, j).normalized();
        if (f > 0 && q.coeffs().dot(previous.coeffs()) < 0) q.coeffs() = -q.coeffs();
        previous = q;
        const float x = static_cast<float>(q.x()), y = static_cast<float>(q.y()), z = static_cast<float>(q.z()),
                    w = static_cast<float>(q.w());
        const float norm = std::sqrt(x * x + y * y + z * z + w * w);
        rotations[4 * f + 0] = x / norm;
        rotations[4 * f + 1] = y / norm;
        rotations[4 * f + 2] = z / norm;
        rotations[4 * f + 3] = w / norm;
      }
      // Translation keys only where the translation leaves the rest value (always for the root).
      bool moves = j == 0;
      for (int f = 0; f < frames && !moves; ++f)
        moves = (motion.translation(f, j) - skeleton.joints[j].rest_translation).cwiseAbs().maxCoeff() > 1e-9;
      if (moves) {
        std::vector<float> translations(3 * frames);
        for (int f = 0; f < frames; ++f)
          for (int c = 0; c < 3; ++c) translations[3 * f + c] = static_cast<float>(motion.translation(f, j)[c]);
        anim.Add(j, "translation", translations, 3);
      }
      // A fixed joint (an end site) that never leaves its rest rotation gets no
      // rotation channel, so that it reads back as fixed.
      bool rotates = skeleton.joints[j].type != JointType::kFixed;
      for (int f = 0; f < frames && !rotates; ++f)
        rotates = !motion.rotation(f, j).isApprox(skeleton.joints[j].rest_rotation, 1e-12);
      if (rotates) anim.Add(j, "rotation", rotations, 4);
    }
    model.animations.push_back(anim.animation());
  }

  // A skin only means something to a mesh that uses it: one per distinct set of
  // inverse bind matrices (each SkinnedMesh carries its own).
  std::vector<std::vector<float>> skin_matrices;
  TextureWriter textures(&builder, &model);
  for (const SkinnedMesh& mesh : animation.meshes)
    AddMesh(mesh, num_joints, &builder, &textures, &model, &skin_matrices);

  if (model.buffers[0].data.empty()) model.buffers.clear();  // glTF forbids empty buffers

  return SerialiseModel(model, options.binary, path);
}

Status WriteGltfIntoSource(const std::string& source_path, const GltfInfo& info, const Motion& motion,
                           const std::string& name, const std::string& out_path, const GltfWriteOptions& options) {
  const int num_joints = static_cast<int>(info.joint_nodes.size());
  if (num_joints == 0 || motion.num_joints != num_joints ||
      static_cast<int>(info.translation_scale.size()) != num_joints)
    return FileError(out_path, "cannot write", "the motion is not of the skeleton read from " + source_path);
  if (motion.num_frames < 1 || !(motion.frame_rate > 0))
    return FileError(out_path, "cannot write", "the motion has no frames or no rate");
  for (double s : info.translation_scale)
    if (!(s > 0)) return FileError(out_path, "cannot write", "a joint's scale is not positive");
  Model model;
  ImageBytes images;
  MOCAP_RETURN_IF_ERROR(LoadModel(source_path, &model, &images));
  for (int node : info.joint_nodes)
    if (node < 0 || node >= static_cast<int>(model.nodes.size()))
      return FileError(out_path, "cannot write", source_path + " has changed since it was read");

  // One buffer: the others appended to buffer 0, bufferViews moved with them;
  // images from URIs embedded.
  if (model.buffers.empty()) model.buffers.resize(1);
  std::vector<size_t> offset(model.buffers.size(), 0);
  for (size_t b = 1; b < model.buffers.size(); ++b) {
    std::vector<unsigned char>& all = model.buffers[0].data;
    all.resize((all.size() + 3) / 4 * 4, 0);
    offset[b] = all.size();
    all.insert(all.end(), model.buffers[b].data.begin(), model.buffers[b].data.end());
  }
  for (tinygltf::BufferView& view : model.bufferViews) {
    if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size()))
      return FileError(source_path, "bufferView", "refers to a buffer that does not exist");
    view.byteOffset += offset[view.buffer];
    view.buffer = 0;
  }
  model.buffers.resize(1);
  model.buffers[0].uri.clear();
  ModelBuilder builder(&model);
  for (auto& [index, bytes] : images) {
    tinygltf::Image& image = model.images[index];
    image.bufferView = builder.AddView(bytes.data(), bytes.size(), 0);
    if (image.mimeType.empty()) image.mimeType = SniffMime(bytes);
    image.uri.clear();
  }

  // The nodes' local transforms, frame by frame: the reader's baking undone.
  const Eigen::Quaterniond base_r_inv = info.root_parent_rotation.conjugate();
  const int frames = motion.num_frames;
  AnimationWriter anim(&builder, name, frames, motion.frame_rate);
  for (int j = 0; j < num_joints; ++j) {
    const int node = info.joint_nodes[j];
    Trs rest;
    MOCAP_RETURN_IF_ERROR(NodeRest(source_path, model, node, &rest));
    std::vector<float> rotations(4 * frames), translations(3 * frames);
    bool rotates = false, moves = j == 0;
    Eigen::Quaterniond previous = Eigen::Quaterniond::Identity();
    for (int f = 0; f < frames; ++f) {
      Eigen::Quaterniond r = motion.rotation(f, j).normalized();
      Eigen::Vector3d t = motion.translation(f, j);
      if (j == 0) {
        r = base_r_inv * r;
        t = base_r_inv * (t - info.root_parent_translation) / info.root_parent_scale;
      } else {
        t /= info.translation_scale[j];
      }
      r.normalize();
      if (f > 0 && r.coeffs().dot(previous.coeffs()) < 0) r.coeffs() = -r.coeffs();
      previous = r;
      rotates = rotates || (!r.isApprox(rest.r, 1e-9) && !r.coeffs().isApprox(-rest.r.coeffs(), 1e-9));
      moves = moves || (t - rest.t).cwiseAbs().maxCoeff() > 1e-9;
      rotations[4 * f + 0] = static_cast<float>(r.x());
      rotations[4 * f + 1] = static_cast<float>(r.y());
      rotations[4 * f + 2] = static_cast<float>(r.z());
      rotations[4 * f + 3] = static_cast<float>(r.w());
      for (int c = 0; c < 3; ++c) translations[3 * f + c] = static_cast<float>(t[c]);
    }
    if (rotates || j == 0) anim.Add(node, "rotation", rotations, 4);
    if (moves) anim.Add(node, "translation", translations, 3);
  }
  model.animations.clear();
  model.animations.push_back(anim.animation());
  model.asset.generator =
      "mocap (into " + (model.asset.generator.empty() ? std::string("a glTF") : model.asset.generator) + ")";

  return SerialiseModel(model, options.binary, out_path);
}

}  // namespace mocap
