#include "user_client/render/gl_api.h"

namespace fr::gl {

StatusOr<GlApi> GlApi::Load(ProcLoader loader) {
  GlApi api;
  const char* missing = nullptr;
  auto load = [&](auto& fn, const char* name) {
    void* p = loader(name);
    if (p == nullptr && missing == nullptr) missing = name;
    fn = reinterpret_cast<std::remove_reference_t<decltype(fn)>>(p);
  };
  load(api.Viewport, "glViewport");
  load(api.Scissor, "glScissor");
  load(api.WindowPos2i, "glWindowPos2i");
  load(api.DrawPixels, "glDrawPixels");
  load(api.ClearColor, "glClearColor");
  load(api.Clear, "glClear");
  load(api.Enable, "glEnable");
  load(api.Disable, "glDisable");
  load(api.Finish, "glFinish");
  load(api.GetError, "glGetError");
  load(api.GetString, "glGetString");
  load(api.ReadPixels, "glReadPixels");
  load(api.PixelStorei, "glPixelStorei");
  load(api.CreateShader, "glCreateShader");
  load(api.ShaderSource, "glShaderSource");
  load(api.CompileShader, "glCompileShader");
  load(api.GetShaderiv, "glGetShaderiv");
  load(api.GetShaderInfoLog, "glGetShaderInfoLog");
  load(api.DeleteShader, "glDeleteShader");
  load(api.CreateProgram, "glCreateProgram");
  load(api.AttachShader, "glAttachShader");
  load(api.BindAttribLocation, "glBindAttribLocation");
  load(api.LinkProgram, "glLinkProgram");
  load(api.GetProgramiv, "glGetProgramiv");
  load(api.GetProgramInfoLog, "glGetProgramInfoLog");
  load(api.UseProgram, "glUseProgram");
  load(api.DeleteProgram, "glDeleteProgram");
  load(api.GetUniformLocation, "glGetUniformLocation");
  load(api.UniformMatrix4fv, "glUniformMatrix4fv");
  load(api.Uniform1f, "glUniform1f");
  load(api.EnableVertexAttribArray, "glEnableVertexAttribArray");
  load(api.VertexAttribPointer, "glVertexAttribPointer");
  load(api.GenBuffers, "glGenBuffers");
  load(api.BindBuffer, "glBindBuffer");
  load(api.BufferData, "glBufferData");
  load(api.DeleteBuffers, "glDeleteBuffers");
  load(api.DrawArrays, "glDrawArrays");
  if (missing != nullptr)
    return UnavailableError(std::string("OpenGL entry point ") + missing + " not found");
  return api;
}

}  // namespace fr::gl
