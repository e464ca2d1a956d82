#include "data/formats.h"

#include "data/bvh.h"
#include "data/c3d.h"
#include "data/gltf.h"
#include "data/io.h"
#include "data/trc.h"

namespace mocap {

FileKind KindOfFile(const std::string& path) {
  const std::string ext = FileExtension(path);
  if (ext == ".c3d" || ext == ".trc") return FileKind::kMarkers;
  if (ext == ".bvh" || ext == ".glb" || ext == ".gltf") return FileKind::kAnimation;
  if (ext == ".yaml" || ext == ".yml" || ext == ".toml" || ext == ".qca" ||
      (ext == ".txt" && path.size() > 8 && FileExtension(path.substr(0, path.size() - 4)) == ".qca"))
    return FileKind::kCameras;
  return FileKind::kUnknown;
}

Status ReadMarkerFile(const std::string& path, MarkerTrajectories* markers) {
  const std::string ext = FileExtension(path);
  if (ext == ".c3d") {
    C3dFile file;
    MOCAP_RETURN_IF_ERROR(ReadC3d(path, &file));
    *markers = std::move(file.markers);
    return Status::Ok();
  }
  if (ext == ".trc") return ReadTrc(path, markers);
  return FileError(path, "", "not a marker file (expected .c3d or .trc)");
}

Status WriteMarkerFile(const std::string& path, const MarkerTrajectories& markers) {
  const std::string ext = FileExtension(path);
  if (ext == ".c3d") return WriteC3d(path, markers);
  if (ext == ".trc") return WriteTrc(path, markers);
  return FileError(path, "", "cannot write markers to this extension (expected .c3d or .trc)");
}

Status ReadAnimationFile(const std::string& path, Animation* animation, double metres_per_unit) {
  const std::string ext = FileExtension(path);
  if (ext == ".bvh") {
    BvhClip clip;
    BvhReadOptions options;
    options.metres_per_unit = metres_per_unit;
    MOCAP_RETURN_IF_ERROR(ReadBvh(path, &clip, options));
    *animation = std::move(clip.animation);
    return Status::Ok();
  }
  if (ext == ".glb" || ext == ".gltf") return ReadGltf(path, animation);
  return FileError(path, "", "not an animation file (expected .bvh, .glb or .gltf)");
}

Status WriteAnimationFile(const std::string& path, const Animation& animation) {
  const std::string ext = FileExtension(path);
  if (ext == ".bvh") return WriteBvh(path, animation);
  if (ext == ".glb" || ext == ".gltf") {
    GltfWriteOptions options;
    options.binary = ext == ".glb";
    return WriteGltf(path, animation, options);
  }
  return FileError(path, "", "cannot write an animation to this extension (expected .bvh, .glb or .gltf)");
}

}  // namespace mocap
