#include "playback/torus_scene.h"

#include <cmath>

#include "data/procedural_body.h"
#include "playback/gl_api.h"
#include "playback/skinning.h"

namespace mocap {
namespace {

const char* kVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
uniform mat4 u_model, u_view, u_projection;
out vec3 v_world;
out vec3 v_normal;
out vec3 v_object;
out vec2 v_uv;
void main() {
  v_uv = a_uv;
  vec4 w = u_model * vec4(a_position, 1.0);
  v_world = w.xyz;
  v_normal = mat3(u_model) * a_normal;
  v_object = a_position;
  gl_Position = u_projection * u_view * w;
}
)";

const char* kFragment = R"(#version 330 core
in vec3 v_world;
in vec3 v_normal;
in vec3 v_object;
in vec2 v_uv;                  // room: the torus's (u, v), interpolated from the grid
uniform int u_mode;            // 0 room, 1 ball, 2 emissive
uniform vec3 u_eye;
uniform vec3 u_light_pos[2];
uniform vec3 u_light_color[2];
uniform vec4 u_terms;          // ambient, diffuse, specular, shininess
uniform float u_attenuation;
uniform float u_pattern;
uniform vec3 u_albedo_a, u_albedo_b, u_color;
out vec4 frag;

float Hash(vec3 p) {            // arithmetic hash (no sin: llvmpipe's sin is a long polynomial)
  p = fract(p * 0.1031);
  p += dot(p, p.zyx + 31.32);
  return fract((p.x + p.y) * p.z);
}
float Noise(vec3 p) {          // trilinear value noise, smoothstep-faded
  vec3 i = floor(p), f = fract(p);
  f = f * f * (3.0 - 2.0 * f);
  float n000 = Hash(i), n100 = Hash(i + vec3(1, 0, 0)), n010 = Hash(i + vec3(0, 1, 0)), n110 = Hash(i + vec3(1, 1, 0));
  float n001 = Hash(i + vec3(0, 0, 1)), n101 = Hash(i + vec3(1, 0, 1)), n011 = Hash(i + vec3(0, 1, 1)), n111 = Hash(i + vec3(1, 1, 1));
  return mix(mix(mix(n000, n100, f.x), mix(n010, n110, f.x), f.y), mix(mix(n001, n101, f.x), mix(n011, n111, f.x), f.y), f.z);
}
vec3 RoomAlbedo(vec3 p, vec2 uv) {
  vec2 tile = uv * vec2(64.0, 12.0) / 6.28318530718;
  vec2 edge = abs(fract(tile) - 0.5);
  float checker = mod(floor(tile.x) + floor(tile.y), 2.0);
  vec3 c = mix(u_albedo_a, u_albedo_b, checker);
  float n = 0.6 * Noise(p * 4.0) + 0.4 * Noise(p * 11.0);
  c *= 0.7 + 0.45 * n;
  if (max(edge.x, edge.y) > 0.46) c *= 0.45;   // grout
  return mix(u_albedo_a, c, u_pattern);
}
vec3 BallAlbedo(vec3 o) {
  if (abs(o.y) < 0.12) return vec3(0.1, 0.25, 0.85);
  return (o.x * o.y * o.z > 0.0) ? vec3(0.9, 0.12, 0.08) : vec3(0.95, 0.95, 0.9);
}
void main() {
  if (u_mode == 2) { frag = vec4(u_color, 1.0); return; }
  vec3 albedo = u_mode == 0 ? RoomAlbedo(v_world, v_uv) : BallAlbedo(normalize(v_object));
  vec3 N = normalize(v_normal), V = normalize(u_eye - v_world);
  vec3 c = u_terms.x * albedo;
  for (int i = 0; i < 2; ++i) {
    vec3 L = u_light_pos[i] - v_world;
    float dist = length(L);
    L /= dist;
    float att = 1.0 / (1.0 + u_attenuation * dist * dist);
    float nl = max(dot(N, L), 0.0);
    float spec = nl > 0.0 ? pow(max(dot(reflect(-L, N), V), 0.0), u_terms.w) : 0.0;
    c += u_light_color[i] * att * (u_terms.y * nl * albedo + u_terms.z * spec);
  }
  frag = vec4(clamp(c, 0.0, 1.0), 1.0);
}
)";

void SphereMesh(int slices, int stacks, std::vector<Eigen::Vector3f>* p, std::vector<Eigen::Vector3f>* n,
                std::vector<uint32_t>* idx) {
  for (int i = 0; i <= stacks; ++i) {
    const double th = M_PI * i / stacks;
    for (int j = 0; j <= slices; ++j) {
      const double ph = 2 * M_PI * j / slices;
      const Eigen::Vector3f v(static_cast<float>(std::sin(th) * std::cos(ph)), static_cast<float>(std::cos(th)),
                              static_cast<float>(std::sin(th) * std::sin(ph)));
      p->push_back(v);
      n->push_back(v);
    }
  }
  for (int i = 0; i < stacks; ++i)
    for (int j = 0; j < slices; ++j) {
      const uint32_t a = i * (slices + 1) + j, b = a + slices + 1;
      idx->insert(idx->end(), {a, b, a + 1, a + 1, b, b + 1});
    }
}

}  // namespace

bool TorusSceneOptions::IsValid(std::string* error) const {
  std::string e;
  if (!(torus.minor > 0 && torus.major > torus.minor && std::isfinite(torus.major)))
    e = "torus needs major > minor > 0";
  else if (ring_segments < 8 || tube_segments < 8 || ring_segments > 4096 || tube_segments > 4096)
    e = "segments must be in [8, 4096]";
  if (error) *error = e;
  return e.empty();
}

Status TorusScene::Create(const TorusSceneOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("TorusScene: options: " + why);
  options_ = options;
  MOCAP_RETURN_IF_ERROR(ShaderProgram::Build("torus scene", kVertex, kFragment, &program_));
  const auto& t = options.torus;
  std::vector<Eigen::Vector3f> p, n;
  std::vector<Eigen::Vector2f> uv;
  std::vector<uint32_t> idx;
  const int nu = options.ring_segments, nv = options.tube_segments;
  for (int i = 0; i <= nu; ++i) {
    const double u = 2 * M_PI * i / nu;
    for (int j = 0; j <= nv; ++j) {
      const double v = 2 * M_PI * j / nv;
      p.push_back(t.Surface(u, v).cast<float>());
      n.push_back((-t.TubeDirection(u, v)).cast<float>());
      uv.emplace_back(static_cast<float>(u), static_cast<float>(v));
    }
  }
  // Indices patch by patch (ring-major, as before within a patch), each
  // patch with the bounding sphere of its vertices.
  const int pu = 4, pv = std::max(1, nv / 4);
  patches_.clear();
  for (int i0 = 0; i0 < nu; i0 += pu)
    for (int j0 = 0; j0 < nv; j0 += pv) {
      Patch patch;
      patch.first_index = static_cast<int>(idx.size());
      Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
      for (int i = i0; i < std::min(nu, i0 + pu); ++i)
        for (int j = j0; j < std::min(nv, j0 + pv); ++j) {
          const uint32_t a = i * (nv + 1) + j, b = a + nv + 1;
          idx.insert(idx.end(), {a, b, a + 1, a + 1, b, b + 1});
          for (const uint32_t k : {a, b, a + 1, b + 1}) {
            lo = lo.cwiseMin(p[k]);
            hi = hi.cwiseMax(p[k]);
          }
        }
      patch.count = static_cast<int>(idx.size()) - patch.first_index;
      patch.centre = 0.5f * (lo + hi);
      for (int i = i0; i <= std::min(nu, i0 + pu); ++i)
        for (int j = j0; j <= std::min(nv, j0 + pv); ++j)
          patch.radius = std::max(patch.radius, (p[i * (nv + 1) + j] - patch.centre).norm());
      patch.radius *= 1.0001f;
      patches_.push_back(patch);
    }
  MOCAP_RETURN_IF_ERROR(room_.Upload(p, n, idx, uv));
  p.clear();
  n.clear();
  idx.clear();
  SphereMesh(48, 24, &p, &n, &idx);
  MOCAP_RETURN_IF_ERROR(sphere_.Upload(p, n, idx));
  loc_model_ = program_.Location("u_model");
  loc_view_ = program_.Location("u_view");
  loc_projection_ = program_.Location("u_projection");
  loc_mode_ = program_.Location("u_mode");
  loc_eye_ = program_.Location("u_eye");
  loc_terms_ = program_.Location("u_terms");
  loc_attenuation_ = program_.Location("u_attenuation");
  loc_pattern_ = program_.Location("u_pattern");
  loc_albedo_a_ = program_.Location("u_albedo_a");
  loc_albedo_b_ = program_.Location("u_albedo_b");
  loc_color_ = program_.Location("u_color");
  loc_light_pos_[0] = program_.Location("u_light_pos[0]");
  loc_light_pos_[1] = program_.Location("u_light_pos[1]");
  loc_light_color_[0] = program_.Location("u_light_color[0]");
  loc_light_color_[1] = program_.Location("u_light_color[1]");
  return Status::Ok();
}

void TorusScene::Setup(const GlCamera& camera, const Eigen::Matrix4f& model, int mode,
                       const std::array<TorusLight, 2>& lights) {
  program_.Use();
  gl::Disable(GL_CULL_FACE);
  const auto& s = options_.shading;
  ShaderProgram::Set(loc_model_, model);
  ShaderProgram::Set(loc_view_, camera.view);
  ShaderProgram::Set(loc_projection_, camera.projection);
  ShaderProgram::Set(loc_mode_, mode);
  ShaderProgram::Set(loc_eye_, camera.eye_in_world);
  ShaderProgram::Set(loc_terms_, Eigen::Vector4f(s.ambient, s.diffuse, s.specular, s.shininess));
  ShaderProgram::Set(loc_attenuation_, s.attenuation);
  ShaderProgram::Set(loc_pattern_, s.pattern);
  ShaderProgram::Set(loc_albedo_a_, s.albedo_a);
  ShaderProgram::Set(loc_albedo_b_, s.albedo_b);
  for (int i = 0; i < 2; ++i) {
    ShaderProgram::Set(loc_light_pos_[i], lights[i].position);
    ShaderProgram::Set(loc_light_color_[i], lights[i].color);
  }
}

void TorusScene::DrawRoom(const GlCamera& camera, const std::array<TorusLight, 2>& lights) {
  Setup(camera, Eigen::Matrix4f::Identity(), 0, lights);
  if (!options_.cull_room) {
    room_.Draw();
    patches_drawn_ = room_patches();
    return;
  }
  // The frustum's six planes from clip = P V (Gribb & Hartmann): row3 +- row_k,
  // normalised so a sphere is outside when its centre is more than its radius behind one.
  const Eigen::Matrix4f m = camera.projection * camera.view;
  Eigen::Vector4f planes[6];
  for (int k = 0; k < 3; ++k) {
    planes[2 * k] = m.row(3) + m.row(k);
    planes[2 * k + 1] = m.row(3) - m.row(k);
  }
  for (Eigen::Vector4f& pl : planes) pl /= pl.head<3>().norm();
  patches_drawn_ = 0;
  int run_first = -1, run_count = 0;  // consecutive visible patches go in one draw
  for (const Patch& patch : patches_) {
    bool inside = true;
    for (const Eigen::Vector4f& pl : planes)
      if (pl.head<3>().dot(patch.centre) + pl.w() < -patch.radius) {
        inside = false;
        break;
      }
    if (!inside) continue;
    ++patches_drawn_;
    if (run_first >= 0 && run_first + run_count == patch.first_index) {
      run_count += patch.count;
    } else {
      if (run_first >= 0) room_.DrawRange(run_first, run_count);
      run_first = patch.first_index;
      run_count = patch.count;
    }
  }
  if (run_first >= 0) room_.DrawRange(run_first, run_count);
}

void TorusScene::DrawBall(const GlCamera& camera, const Eigen::Vector3d& centre, const Eigen::Quaterniond& q,
                          double radius, const std::array<TorusLight, 2>& lights) {
  Eigen::Matrix4f model = Eigen::Matrix4f::Identity();
  model.block<3, 3>(0, 0) = (q.toRotationMatrix() * radius).cast<float>();
  model.block<3, 1>(0, 3) = centre.cast<float>();
  Setup(camera, model, 1, lights);
  sphere_.Draw();
}

void TorusScene::DrawLightMarkers(const GlCamera& camera, const std::array<TorusLight, 2>& lights) {
  for (const TorusLight& l : lights) {
    Eigen::Matrix4f model = Eigen::Matrix4f::Identity();
    model.block<3, 3>(0, 0) *= l.radius;
    model.block<3, 1>(0, 3) = l.position;
    Setup(camera, model, 2, lights);
    ShaderProgram::Set(loc_color_, Eigen::Vector3f(l.color.cwiseMin(1.0f)));
    sphere_.Draw();
  }
}

Eigen::Vector3f ShadeRoomReference(const TorusShadingOptions& s, const Eigen::Vector3f& point,
                                   const Eigen::Vector3f& normal, const Eigen::Vector3f& eye,
                                   const std::array<TorusLight, 2>& lights) {
  const Eigen::Vector3f albedo = s.albedo_a, N = normal.normalized(), V = (eye - point).normalized();
  Eigen::Vector3f c = s.ambient * albedo;
  for (const TorusLight& l : lights) {
    Eigen::Vector3f L = l.position - point;
    const float dist = L.norm();
    L /= dist;
    const float att = 1.0f / (1.0f + s.attenuation * dist * dist);
    const float nl = std::max(N.dot(L), 0.0f);
    const Eigen::Vector3f R = 2.0f * N.dot(L) * N - L;
    const float spec = nl > 0 ? std::pow(std::max(R.dot(V), 0.0f), s.shininess) : 0.0f;
    c += l.color.cwiseProduct(att * (s.diffuse * nl * albedo + Eigen::Vector3f::Constant(s.specular * spec)));
  }
  return c.cwiseMax(0.0f).cwiseMin(1.0f);
}

Camera LookAtCamera(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up, int width,
                    int height, double hfov) {
  Camera c;
  c.name = "torus";
  c.width = width;
  c.height = height;
  const double f = 0.5 * width / std::tan(0.5 * hfov);
  c.K << f, 0, 0.5 * (width - 1), 0, f, 0.5 * (height - 1), 0, 0, 1;
  c.cam_from_world = CamFromWorldLookAt(eye, target, up);
  return c;
}

// ---------------------------------------------------------------- OrbitPath

Status OrbitPath::Create(const TorusFrame& torus, double period, double look_down, double u0) {
  if (!(period > 0.5 && period < 1e4)) return Status::Error("OrbitPath: period must be in (0.5, 1e4) s");
  torus_ = torus;
  period_ = period;
  look_down_ = look_down;
  // Keys: a lap in u, weaving in v, breathing in r; the first two keys repeat
  // past the end so the loop point is smooth enough (C2 within the lap).
  std::vector<double> times;
  std::vector<Eigen::VectorXd> keys;
  const int n = 8;
  for (int k = -1; k <= n + 1; ++k) {
    times.push_back(period * k / n);
    Eigen::VectorXd key(3);
    key << u0 + 2 * M_PI * k / n, 0.45 * std::sin(2 * M_PI * 2 * k / n),
        torus.minor * (0.16 + 0.05 * std::cos(2 * M_PI * 3 * k / n));
    keys.push_back(key);
  }
  return path_.Fit(times, keys);
}

Eigen::Vector3d OrbitPath::FromParameters(const Eigen::VectorXd& uvr) const {
  return torus_.Centre(uvr[0]) + uvr[2] * torus_.TubeDirection(uvr[0], uvr[1]);
}

Eigen::Vector3d OrbitPath::Position(double t) const {
  const double lap = std::floor(t / period_);
  Eigen::VectorXd uvr = path_.Evaluate(t - lap * period_);
  uvr[0] += 2 * M_PI * lap;
  return FromParameters(uvr);
}

Eigen::Vector3d OrbitPath::Tangent(double t) const {
  const double h = 1e-4;
  return (Position(t + h) - Position(t - h)).normalized();
}

Camera OrbitPath::CameraAt(double t, int width, int height, double hfov) const {
  const double lap = std::floor(t / period_);
  const Eigen::VectorXd uvr = path_.Evaluate(t - lap * period_);
  const Eigen::Vector3d eye = Position(t);
  const Eigen::Vector3d d = torus_.TubeDirection(uvr[0], uvr[1]);  // towards the floor under the camera
  const Eigen::Vector3d forward = (Tangent(t) + look_down_ * d).normalized();
  return LookAtCamera(eye, eye + forward, -d, width, height, hfov);
}

// ---------------------------------------------------------------- TorusPlayer

bool TorusPlayerOptions::IsValid(std::string* error) const {
  std::string e;
  RenderTargetOptions rt;
  rt.width = width;
  rt.height = height;
  rt.msaa_samples = msaa_samples;
  rt.supersample = supersample;
  EngineOptions eo;
  eo.dt = dt;
  FollowCameraOptions follow_checked = follow;  // its size and field of view are the player's
  follow_checked.width = width;
  follow_checked.height = height;
  follow_checked.hfov = hfov;  // checked above it in the chain
  if (!rt.IsValid(&e)) {
  } else if (!eo.IsValid(&e)) {
  } else if (!scene.IsValid(&e)) {
  } else if (!ball.IsValid(scene.torus, &e)) {
  } else if (!jump.IsValid(&e)) {
  } else if (!(hfov > 0.1 && hfov < 3.0)) {
    e = "hfov must be in (0.1, 3) rad";
  } else if (!(orbit_period > 0.5 && orbit_period < 1e4)) {
    e = "orbit_period must be in (0.5, 1e4) s";
  } else if (!std::isfinite(orbit_behind)) {
    e = "orbit_behind must be finite";
  } else if (!follow_checked.IsValid(&e)) {
    e = "follow: " + e;
  } else if (!(light_restitution >= 0 && light_restitution <= 1)) {
    e = "light_restitution must be in [0, 1]";
  } else {
    const GroundSurface g = scene.torus.Ground();
    for (const auto& p : light_positions)
      if (!(g.HeightAbove(p) > 0.1)) e = "light positions must be inside the tube";
  }
  if (error) *error = e;
  return e.empty();
}

Status TorusPlayer::Create(const TorusPlayerOptions& options, const Skeleton& skeleton, const Motion& motion,
                           const SkinnedMesh* mesh) {
  return Create(options, skeleton, motion, mesh ? std::vector<SkinnedMesh>{*mesh} : std::vector<SkinnedMesh>{});
}

Status TorusPlayer::Create(const TorusPlayerOptions& options, const Skeleton& skeleton, const Motion& motion,
                           const std::vector<SkinnedMesh>& meshes) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("TorusPlayer: options: " + why);
  options_ = options;
  EngineOptions eo;
  eo.dt = options.dt;
  MOCAP_RETURN_IF_ERROR(engine_.Create(eo));
  for (int i = 0; i < 2; ++i)
    lights_[i] = std::make_unique<BouncingLight>(options.scene.torus, options.light_positions[i],
                                                 options.light_velocities[i], options.light_restitution);
  MOCAP_RETURN_IF_ERROR(ball_.Create(options.scene.torus, options.ball));
  MOCAP_RETURN_IF_ERROR(character_.Create(skeleton, motion, options.jump, &ball_));
  MOCAP_RETURN_IF_ERROR(
      orbit_.Create(options.scene.torus, options.orbit_period, 0.35, options.character_u0 - options.orbit_behind));
  engine_.Add(lights_[0].get());
  engine_.Add(lights_[1].get());
  engine_.Add(&ball_);
  engine_.Add(&character_);
  body_meshes_ = meshes;
  if (body_meshes_.empty()) {
    ProceduralBodyOptions po;
    po.color = {0.85f, 0.55f, 0.35f, 1.0f};
    body_meshes_.emplace_back();
    MOCAP_RETURN_IF_ERROR(BuildProceduralBody(skeleton, po, &body_meshes_.back()));
  }
  double reach = 0;
  for (const SkinnedMesh& m : body_meshes_) {
    if (Status st = m.Validate(skeleton.num_joints()); !st.ok())
      return Status::Error("TorusPlayer: mesh '" + m.name + "': " + st.message());
    reach = std::max(reach, BodyReach(m));
  }
  // The follow camera stays behind the way the clip travels round the ring, after the character in the engine.
  FollowCameraOptions fo = options.follow;
  fo.width = options.width;
  fo.height = options.height;
  fo.hfov = options.hfov;
  MOCAP_RETURN_IF_ERROR(follow_.Create(options.scene.torus, fo, &character_, reach, FollowSide(motion)));
  engine_.Add(&follow_);
  num_joints_ = skeleton.num_joints();
  head_ = std::max(0, skeleton.FindJoint("head"));
  RenderTargetOptions rt;
  rt.width = options.width;
  rt.height = options.height;
  rt.msaa_samples = options.msaa_samples;
  rt.supersample = options.supersample;
  MOCAP_RETURN_IF_ERROR(target_.Create(rt));
  if (options.inset_pov) {
    RenderTargetOptions inset = rt;
    inset.width = std::max(16, options.width / 4);
    inset.height = std::max(16, options.height / 4);
    MOCAP_RETURN_IF_ERROR(inset_target_.Create(inset));
    inset_rgba_.resize(static_cast<size_t>(inset.width) * inset.height * 4);
  }
  MOCAP_RETURN_IF_ERROR(renderer_.Create());
  MOCAP_RETURN_IF_ERROR(scene_.Create(options.scene));
  bodies_.clear();
  for (const SkinnedMesh& m : body_meshes_) {
    bodies_.push_back(std::make_unique<GpuSkinnedMesh>());
    MOCAP_RETURN_IF_ERROR(bodies_.back()->Upload(m, num_joints_));
  }
  skins_.assign(body_meshes_.size(), {});
  return Status::Ok();
}

bool ParseTorusCamera(const std::string& name, TorusCameraKind* kind) {
  for (const TorusCameraKind k : {TorusCameraKind::kPov, TorusCameraKind::kOrbit, TorusCameraKind::kFollow})
    if (name == TorusCameraName(k)) {
      *kind = k;
      return true;
    }
  return false;
}

const char* TorusCameraName(TorusCameraKind kind) {
  switch (kind) {
    case TorusCameraKind::kPov:
      return "pov";
    case TorusCameraKind::kOrbit:
      return "orbit";
    case TorusCameraKind::kFollow:
      return "follow";
  }
  return "pov";
}

Camera TorusPlayer::CurrentCamera() const { return CameraOf(options_.camera); }

Camera TorusPlayer::CameraOf(TorusCameraKind kind) const {
  if (kind == TorusCameraKind::kOrbit)
    return orbit_.CameraAt(engine_.time(), options_.width, options_.height, options_.hfov);
  if (kind == TorusCameraKind::kFollow) return follow_.CurrentCamera();
  std::vector<Rigid3d> pose;
  character_.Pose(&pose);
  const Rigid3d& head = pose[head_];
  // From the head, a little in front of the face (+z of the root frame), towards the ball.
  const Eigen::Vector3d eye = head.translation + pose[0].rotation * Eigen::Vector3d(0, 0.05, 0.15);
  Eigen::Vector3d target = ball_.centre();
  if ((target - eye).norm() < 1e-3) target = eye + pose[0].rotation * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d up = options_.scene.torus.Ground().Up(pose[0].translation);
  return LookAtCamera(eye, target, up, options_.width, options_.height, options_.hfov);
}

bool TorusPlayer::SurfacePointAt(double x, double y, Eigen::Vector3d* point) const {
  const Camera cam = CurrentCamera();
  if (!(x >= -0.5 && y >= -0.5 && x <= cam.width - 0.5 && y <= cam.height - 0.5)) return false;
  const Eigen::Vector3d ray_cam = cam.K.inverse() * Eigen::Vector3d(x, y, 1.0);
  const Eigen::Vector3d dir = (cam.cam_from_world.rotation.conjugate() * ray_cam).normalized();
  const Eigen::Vector3d origin = cam.center_in_world();
  const GroundSurface g = options_.scene.torus.Ground();
  if (!(g.HeightAbove(origin) > 0)) return false;  // a camera outside the room sees nothing of its inside
  // March in steps well under the tube's radius to the first exit, then bisect.
  const double step = options_.scene.torus.minor / 16;
  const double far = 4 * (options_.scene.torus.major + options_.scene.torus.minor);
  double lo = 0, hi = -1;
  for (double t = step; t <= far; t += step) {
    if (g.HeightAbove(origin + t * dir) <= 0) {
      hi = t;
      break;
    }
    lo = t;
  }
  if (hi < 0) return false;
  for (int i = 0; i < 100 && hi - lo > 1e-12; ++i) {
    const double mid = 0.5 * (lo + hi);
    (g.HeightAbove(origin + mid * dir) > 0 ? lo : hi) = mid;
  }
  *point = origin + 0.5 * (lo + hi) * dir;
  return true;
}

bool TorusPlayer::JumpTowardsPixel(double x, double y, Eigen::Vector3d* point) {
  Eigen::Vector3d p;
  if (!SurfacePointAt(x, y, &p)) return false;
  if (point) *point = p;
  return character_.RequestJumpTo(p);
}

Status TorusPlayer::DrawView(const Camera& camera, bool draw_body, const std::array<TorusLight, 2>& lights) {
  GlCamera cam;
  MOCAP_RETURN_IF_ERROR(MakeGlCamera(camera, 0.03, 40.0, &cam));
  // Nearest first: the ball, the light markers and the character, then the
  // room, whose costly fragments behind them the depth test drops early.
  scene_.DrawBall(cam, ball_.centre(), ball_.orientation(), ball_.radius(), lights);
  scene_.DrawLightMarkers(cam, lights);
  if (draw_body) {
    Shading shading;
    const Eigen::Vector3f to_light = lights[0].position - pose_[0].translation.cast<float>();
    shading.light_in_world = to_light.normalized();
    shading.ambient = 0.35f;
    shading.diffuse = 0.65f;
    for (size_t i = 0; i < bodies_.size(); ++i)
      MOCAP_RETURN_IF_ERROR(renderer_.DrawSkinned(cam, *bodies_[i], skins_[i], shading));
  }
  scene_.DrawRoom(cam, lights);
  return Status::Ok();
}

Status TorusPlayer::Render(unsigned char* rgba, size_t bytes) {
  std::array<TorusLight, 2> lights;
  const Eigen::Vector3f colors[2] = {Eigen::Vector3f(1.0f, 0.92f, 0.8f), Eigen::Vector3f(0.55f, 0.7f, 1.0f)};
  for (int i = 0; i < 2; ++i) {
    lights[i].position = lights_[i]->position().cast<float>();
    lights[i].color = colors[i];
    lights[i].radius = static_cast<float>(lights_[i]->radius());
  }
  character_.Pose(&pose_);
  for (size_t i = 0; i < body_meshes_.size(); ++i) ComputeSkinMatrices(pose_, body_meshes_[i], &skins_[i]);
  const Eigen::Vector4f clear(0.02f, 0.02f, 0.03f, 1);
  target_.Begin(clear);
  // The point of view is the character's own: its body is not drawn there.
  MOCAP_RETURN_IF_ERROR(DrawView(CurrentCamera(), options_.camera != TorusCameraKind::kPov, lights));
  MOCAP_RETURN_IF_ERROR(target_.ReadRgba(rgba, bytes));
  if (!options_.inset_pov) return Status::Ok();
  const int iw = inset_target_.width(), ih = inset_target_.height();
  Camera pov = CameraOf(TorusCameraKind::kPov);
  const double s = static_cast<double>(iw) / options_.width;
  pov.width = iw;
  pov.height = ih;
  pov.K << pov.K(0, 0) * s, 0, 0.5 * (iw - 1), 0, pov.K(1, 1) * s, 0.5 * (ih - 1), 0, 0, 1;
  inset_target_.Begin(clear);
  MOCAP_RETURN_IF_ERROR(DrawView(pov, false, lights));
  MOCAP_RETURN_IF_ERROR(inset_target_.ReadRgba(inset_rgba_.data(), inset_rgba_.size()));
  // Top right, `border` px in from the edges, framed by `border` px of white.
  const int border = 2, x0 = options_.width - iw - 2 * border, y0 = 2 * border;
  for (int y = y0 - border; y < y0 + ih + border; ++y)
    for (int x = x0 - border; x < x0 + iw + border; ++x) {
      if (x < 0 || y < 0 || x >= options_.width || y >= options_.height) continue;
      unsigned char* out = rgba + (static_cast<size_t>(y) * options_.width + x) * 4;
      const bool inside = x >= x0 && y >= y0 && x < x0 + iw && y < y0 + ih;
      const unsigned char* in = inside ? &inset_rgba_[(static_cast<size_t>(y - y0) * iw + (x - x0)) * 4] : nullptr;
      for (int c = 0; c < 4; ++c) out[c] = inside ? in[c] : 255;
    }
  return Status::Ok();
}

}  // namespace mocap
