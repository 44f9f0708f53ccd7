// GlApi: the OpenGL entry points the renderer uses, loaded through the current backend's
// GetProcAddress (OSMesaGetProcAddress or glfwGetProcAddress). The project never links libGL
// and never calls a gl* symbol directly, so OSMesa and a windowing GL can coexist in one
// binary without dispatching to the wrong library.
#pragma once

#include <GL/gl.h>

#include "core/status.h"

namespace fr::gl {

#ifndef APIENTRY
#define APIENTRY
#endif

struct GlApi {
  void(APIENTRY* Viewport)(GLint, GLint, GLsizei, GLsizei) = nullptr;
  void(APIENTRY* Scissor)(GLint, GLint, GLsizei, GLsizei) = nullptr;
  void(APIENTRY* ClearColor)(GLfloat, GLfloat, GLfloat, GLfloat) = nullptr;
  void(APIENTRY* Clear)(GLbitfield) = nullptr;
  void(APIENTRY* Enable)(GLenum) = nullptr;
  void(APIENTRY* Disable)(GLenum) = nullptr;
  void(APIENTRY* Finish)() = nullptr;
  GLenum(APIENTRY* GetError)() = nullptr;
  const GLubyte*(APIENTRY* GetString)(GLenum) = nullptr;
  void(APIENTRY* ReadPixels)(GLint, GLint, GLsizei, GLsizei, GLenum, GLenum, void*) = nullptr;
  void(APIENTRY* PixelStorei)(GLenum, GLint) = nullptr;
  GLuint(APIENTRY* CreateShader)(GLenum) = nullptr;
  void(APIENTRY* ShaderSource)(GLuint, GLsizei, const char* const*, const GLint*) = nullptr;
  void(APIENTRY* CompileShader)(GLuint) = nullptr;
  void(APIENTRY* GetShaderiv)(GLuint, GLenum, GLint*) = nullptr;
  void(APIENTRY* GetShaderInfoLog)(GLuint, GLsizei, GLsizei*, char*) = nullptr;
  void(APIENTRY* DeleteShader)(GLuint) = nullptr;
  GLuint(APIENTRY* CreateProgram)() = nullptr;
  void(APIENTRY* AttachShader)(GLuint, GLuint) = nullptr;
  void(APIENTRY* BindAttribLocation)(GLuint, GLuint, const char*) = nullptr;
  void(APIENTRY* LinkProgram)(GLuint) = nullptr;
  void(APIENTRY* GetProgramiv)(GLuint, GLenum, GLint*) = nullptr;
  void(APIENTRY* GetProgramInfoLog)(GLuint, GLsizei, GLsizei*, char*) = nullptr;
  void(APIENTRY* UseProgram)(GLuint) = nullptr;
  void(APIENTRY* DeleteProgram)(GLuint) = nullptr;
  GLint(APIENTRY* GetUniformLocation)(GLuint, const char*) = nullptr;
  void(APIENTRY* UniformMatrix4fv)(GLint, GLsizei, GLboolean, const GLfloat*) = nullptr;
  void(APIENTRY* Uniform1f)(GLint, GLfloat) = nullptr;
  void(APIENTRY* EnableVertexAttribArray)(GLuint) = nullptr;
  void(APIENTRY* VertexAttribPointer)(GLuint, GLint, GLenum, GLboolean, GLsizei,
                                      const void*) = nullptr;
  void(APIENTRY* GenBuffers)(GLsizei, GLuint*) = nullptr;
  void(APIENTRY* BindBuffer)(GLenum, GLuint) = nullptr;
  void(APIENTRY* BufferData)(GLenum, std::ptrdiff_t, const void*, GLenum) = nullptr;
  void(APIENTRY* DeleteBuffers)(GLsizei, const GLuint*) = nullptr;
  void(APIENTRY* DrawArrays)(GLenum, GLint, GLsizei) = nullptr;
  void(APIENTRY* WindowPos2i)(GLint, GLint) = nullptr;
  void(APIENTRY* DrawPixels)(GLsizei, GLsizei, GLenum, GLenum, const void*) = nullptr;

  using ProcLoader = void* (*)(const char* name);
  // Loads every entry point; kUnavailable names the first one missing.
  static StatusOr<GlApi> Load(ProcLoader loader);
};

}  // namespace fr::gl
