#pragma once
// The OpenGL 3.3 core entry points the renderer uses, loaded through the context backend's
// GetProcAddress (OSMesa and EGL dispatch differently, so each context has its own table).
#include <GL/glcorearb.h>

#include <string>

namespace vifault::render::detail {

// X-macro list: (return-type-free) name and its glcorearb.h function-pointer type.
#define VIFAULT_GL_FUNCTIONS(X)                                     \
  X(glGetString, PFNGLGETSTRINGPROC)                                \
  X(glGetError, PFNGLGETERRORPROC)                                  \
  X(glGetIntegerv, PFNGLGETINTEGERVPROC)                            \
  X(glViewport, PFNGLVIEWPORTPROC)                                  \
  X(glEnable, PFNGLENABLEPROC)                                      \
  X(glDisable, PFNGLDISABLEPROC)                                    \
  X(glDepthFunc, PFNGLDEPTHFUNCPROC)                                \
  X(glClearBufferfv, PFNGLCLEARBUFFERFVPROC)                        \
  X(glReadPixels, PFNGLREADPIXELSPROC)                              \
  X(glPixelStorei, PFNGLPIXELSTOREIPROC)                            \
  X(glFinish, PFNGLFINISHPROC)                                      \
  X(glGenFramebuffers, PFNGLGENFRAMEBUFFERSPROC)                    \
  X(glDeleteFramebuffers, PFNGLDELETEFRAMEBUFFERSPROC)              \
  X(glBindFramebuffer, PFNGLBINDFRAMEBUFFERPROC)                    \
  X(glFramebufferRenderbuffer, PFNGLFRAMEBUFFERRENDERBUFFERPROC)    \
  X(glCheckFramebufferStatus, PFNGLCHECKFRAMEBUFFERSTATUSPROC)      \
  X(glBlitFramebuffer, PFNGLBLITFRAMEBUFFERPROC)                    \
  X(glDrawBuffers, PFNGLDRAWBUFFERSPROC)                            \
  X(glReadBuffer, PFNGLREADBUFFERPROC)                              \
  X(glGenRenderbuffers, PFNGLGENRENDERBUFFERSPROC)                  \
  X(glDeleteRenderbuffers, PFNGLDELETERENDERBUFFERSPROC)            \
  X(glBindRenderbuffer, PFNGLBINDRENDERBUFFERPROC)                  \
  X(glRenderbufferStorage, PFNGLRENDERBUFFERSTORAGEPROC)            \
  X(glRenderbufferStorageMultisample, PFNGLRENDERBUFFERSTORAGEMULTISAMPLEPROC) \
  X(glGenTextures, PFNGLGENTEXTURESPROC)                            \
  X(glDeleteTextures, PFNGLDELETETEXTURESPROC)                      \
  X(glBindTexture, PFNGLBINDTEXTUREPROC)                            \
  X(glActiveTexture, PFNGLACTIVETEXTUREPROC)                        \
  X(glTexImage2D, PFNGLTEXIMAGE2DPROC)                              \
  X(glTexParameteri, PFNGLTEXPARAMETERIPROC)                        \
  X(glTexParameterf, PFNGLTEXPARAMETERFPROC)                        \
  X(glGenerateMipmap, PFNGLGENERATEMIPMAPPROC)                      \
  X(glCreateShader, PFNGLCREATESHADERPROC)                          \
  X(glDeleteShader, PFNGLDELETESHADERPROC)                          \
  X(glShaderSource, PFNGLSHADERSOURCEPROC)                          \
  X(glCompileShader, PFNGLCOMPILESHADERPROC)                        \
  X(glGetShaderiv, PFNGLGETSHADERIVPROC)                            \
  X(glGetShaderInfoLog, PFNGLGETSHADERINFOLOGPROC)                  \
  X(glCreateProgram, PFNGLCREATEPROGRAMPROC)                        \
  X(glDeleteProgram, PFNGLDELETEPROGRAMPROC)                        \
  X(glAttachShader, PFNGLATTACHSHADERPROC)                          \
  X(glLinkProgram, PFNGLLINKPROGRAMPROC)                            \
  X(glGetProgramiv, PFNGLGETPROGRAMIVPROC)                          \
  X(glGetProgramInfoLog, PFNGLGETPROGRAMINFOLOGPROC)                \
  X(glUseProgram, PFNGLUSEPROGRAMPROC)                              \
  X(glGetUniformLocation, PFNGLGETUNIFORMLOCATIONPROC)              \
  X(glUniform1i, PFNGLUNIFORM1IPROC)                                \
  X(glUniform1f, PFNGLUNIFORM1FPROC)                                \
  X(glUniform4fv, PFNGLUNIFORM4FVPROC)                              \
  X(glUniformMatrix4fv, PFNGLUNIFORMMATRIX4FVPROC)                  \
  X(glGenVertexArrays, PFNGLGENVERTEXARRAYSPROC)                    \
  X(glDeleteVertexArrays, PFNGLDELETEVERTEXARRAYSPROC)              \
  X(glBindVertexArray, PFNGLBINDVERTEXARRAYPROC)                    \
  X(glGenBuffers, PFNGLGENBUFFERSPROC)                              \
  X(glDeleteBuffers, PFNGLDELETEBUFFERSPROC)                        \
  X(glBindBuffer, PFNGLBINDBUFFERPROC)                              \
  X(glBufferData, PFNGLBUFFERDATAPROC)                              \
  X(glVertexAttribPointer, PFNGLVERTEXATTRIBPOINTERPROC)            \
  X(glEnableVertexAttribArray, PFNGLENABLEVERTEXATTRIBARRAYPROC)    \
  X(glDrawElements, PFNGLDRAWELEMENTSPROC)

/// Function table of one GL context.
struct GlFunctions {
#define VIFAULT_GL_MEMBER(name, type) type name = nullptr;
  VIFAULT_GL_FUNCTIONS(VIFAULT_GL_MEMBER)
#undef VIFAULT_GL_MEMBER
};

}  // namespace vifault::render::detail
