#include "playback/shader.h"

#include <vector>

#include "playback/gl_api.h"

namespace mocap {

std::string FoldLog(const std::string& log) {
  std::string out;
  std::string line;
  auto flush = [&] {
    const size_t b = line.find_first_not_of(" \t\r");
    if (b != std::string::npos) {
      const size_t e = line.find_last_not_of(" \t\r");
      if (!out.empty()) out += "; ";
      out += line.substr(b, e - b + 1);
    }
    line.clear();
  };
  for (char c : log) {
    if (c == '\n' || c == '\0')
      flush();
    else
      line += c;
  }
  flush();
  return out.empty() ? std::string("(no log)") : out;
}

namespace {

Status CompileStage(const std::string& name, GLenum stage, const std::string& source, GlHandle* out) {
  const char* stage_name = stage == GL_VERTEX_SHADER ? "vertex stage" : "fragment stage";
  GlHandle shader(GlObjectKind::kShader, gl::CreateShader(stage));
  if (!shader) return Status::Error("shader '" + name + "': " + stage_name + ": glCreateShader failed");
  const char* text = source.c_str();
  const GLint length = static_cast<GLint>(source.size());
  gl::ShaderSource(shader.id(), 1, &text, &length);
  gl::CompileShader(shader.id());
  GLint ok = GL_FALSE;
  gl::GetShaderiv(shader.id(), GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    GLint size = 0;
    gl::GetShaderiv(shader.id(), GL_INFO_LOG_LENGTH, &size);
    std::vector<char> log(static_cast<size_t>(size > 0 ? size : 1), '\0');
    gl::GetShaderInfoLog(shader.id(), static_cast<GLsizei>(log.size()), nullptr, log.data());
    return Status::Error("shader '" + name + "': " + stage_name + ": " + FoldLog(std::string(log.data())));
  }
  *out = std::move(shader);
  return Status::Ok();
}

}  // namespace

Status ShaderProgram::Build(const std::string& name, const std::string& vertex_source,
                            const std::string& fragment_source, ShaderProgram* out) {
  if (!gl::FunctionsLoaded()) return Status::Error("shader '" + name + "': no OpenGL context");
  GlHandle vs, fs;
  MOCAP_RETURN_IF_ERROR(CompileStage(name, GL_VERTEX_SHADER, vertex_source, &vs));
  MOCAP_RETURN_IF_ERROR(CompileStage(name, GL_FRAGMENT_SHADER, fragment_source, &fs));
  GlHandle program = GlHandle::Make(GlObjectKind::kProgram);
  if (!program) return Status::Error("shader '" + name + "': glCreateProgram failed");
  gl::AttachShader(program.id(), vs.id());
  gl::AttachShader(program.id(), fs.id());
  gl::LinkProgram(program.id());
  gl::DetachShader(program.id(), vs.id());
  gl::DetachShader(program.id(), fs.id());
  GLint ok = GL_FALSE;
  gl::GetProgramiv(program.id(), GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    GLint size = 0;
    gl::GetProgramiv(program.id(), GL_INFO_LOG_LENGTH, &size);
    std::vector<char> log(static_cast<size_t>(size > 0 ? size : 1), '\0');
    gl::GetProgramInfoLog(program.id(), static_cast<GLsizei>(log.size()), nullptr, log.data());
    return Status::Error("shader '" + name + "': link: " + FoldLog(std::string(log.data())));
  }
  out->program_ = std::move(program);
  return gl::CheckError(("building shader '" + name + "'").c_str());
}

void ShaderProgram::Use() const { gl::UseProgram(program_.id()); }

int ShaderProgram::Location(const char* name) const { return gl::GetUniformLocation(program_.id(), name); }

void ShaderProgram::Set(int location, int value) { gl::Uniform1i(location, value); }
void ShaderProgram::Set(int location, float value) { gl::Uniform1f(location, value); }
void ShaderProgram::Set(int location, const Eigen::Vector3f& value) { gl::Uniform3fv(location, 1, value.data()); }
void ShaderProgram::Set(int location, const Eigen::Vector4f& value) { gl::Uniform4fv(location, 1, value.data()); }
void ShaderProgram::Set(int location, const Eigen::Matrix4f& value) {
  gl::UniformMatrix4fv(location, 1, GL_FALSE, value.data());
}
void ShaderProgram::SetMatrices(int location, const Eigen::Matrix4f* values, int count) {
  static_assert(sizeof(Eigen::Matrix4f) == 16 * sizeof(float), "matrices must be packed");
  gl::UniformMatrix4fv(location, count, GL_FALSE, values->data());
}

}  // namespace mocap
