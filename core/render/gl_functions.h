// GlFunctions: the table of OpenGL 4.5 core entry points the renderer uses, filled through a
// backend's GetProcAddress (nothing links libGL). Types come from <GL/glcorearb.h> (PFN
// typedefs only, no prototypes). Depends on core/util/error.h.
#pragma once

#include <GL/glcorearb.h>

#include <functional>
#include <string>
#include <string_view>

// X(name, PFN type): entry points without which a context is refused. Add here what the
// raycaster needs; the loader names the first one a driver does not give.
#define TRACEVOL_GL_REQUIRED_FUNCTIONS(X)                            \
    /* state and queries */                                          \
    X(glGetError, PFNGLGETERRORPROC)                                 \
    X(glGetString, PFNGLGETSTRINGPROC)                               \
    X(glGetStringi, PFNGLGETSTRINGIPROC)                             \
    X(glGetIntegerv, PFNGLGETINTEGERVPROC)                           \
    X(glGetFloatv, PFNGLGETFLOATVPROC)                               \
    X(glEnable, PFNGLENABLEPROC)                                     \
    X(glDisable, PFNGLDISABLEPROC)                                   \
    X(glIsEnabled, PFNGLISENABLEDPROC)                               \
    X(glBlendFunc, PFNGLBLENDFUNCPROC)                               \
    X(glBlendFuncSeparate, PFNGLBLENDFUNCSEPARATEPROC)               \
    X(glBlendEquation, PFNGLBLENDEQUATIONPROC)                       \
    X(glBlendEquationSeparate, PFNGLBLENDEQUATIONSEPARATEPROC)       \
    X(glDepthFunc, PFNGLDEPTHFUNCPROC)                               \
    X(glDepthMask, PFNGLDEPTHMASKPROC)                               \
    X(glColorMask, PFNGLCOLORMASKPROC)                               \
    X(glCullFace, PFNGLCULLFACEPROC)                                 \
    X(glFrontFace, PFNGLFRONTFACEPROC)                               \
    X(glPixelStorei, PFNGLPIXELSTOREIPROC)                           \
    X(glViewport, PFNGLVIEWPORTPROC)                                 \
    X(glScissor, PFNGLSCISSORPROC)                                   \
    X(glClear, PFNGLCLEARPROC)                                       \
    X(glClearColor, PFNGLCLEARCOLORPROC)                             \
    X(glClearDepth, PFNGLCLEARDEPTHPROC)                             \
    X(glClearBufferfv, PFNGLCLEARBUFFERFVPROC)                       \
    X(glClearBufferiv, PFNGLCLEARBUFFERIVPROC)                       \
    X(glFinish, PFNGLFINISHPROC)                                     \
    X(glFlush, PFNGLFLUSHPROC)                                       \
    X(glReadPixels, PFNGLREADPIXELSPROC)                             \
    X(glReadBuffer, PFNGLREADBUFFERPROC)                             \
    X(glDrawBuffer, PFNGLDRAWBUFFERPROC)                             \
    X(glDrawBuffers, PFNGLDRAWBUFFERSPROC)                           \
    /* shaders and programs */                                       \
    X(glCreateShader, PFNGLCREATESHADERPROC)                         \
    X(glShaderSource, PFNGLSHADERSOURCEPROC)                         \
    X(glCompileShader, PFNGLCOMPILESHADERPROC)                       \
    X(glGetShaderiv, PFNGLGETSHADERIVPROC)                           \
    X(glGetShaderInfoLog, PFNGLGETSHADERINFOLOGPROC)                 \
    X(glDeleteShader, PFNGLDELETESHADERPROC)                         \
    X(glCreateProgram, PFNGLCREATEPROGRAMPROC)                       \
    X(glAttachShader, PFNGLATTACHSHADERPROC)                         \
    X(glDetachShader, PFNGLDETACHSHADERPROC)                         \
    X(glLinkProgram, PFNGLLINKPROGRAMPROC)                           \
    X(glValidateProgram, PFNGLVALIDATEPROGRAMPROC)                   \
    X(glGetProgramiv, PFNGLGETPROGRAMIVPROC)                         \
    X(glGetProgramInfoLog, PFNGLGETPROGRAMINFOLOGPROC)               \
    X(glUseProgram, PFNGLUSEPROGRAMPROC)                             \
    X(glDeleteProgram, PFNGLDELETEPROGRAMPROC)                       \
    X(glGetUniformLocation, PFNGLGETUNIFORMLOCATIONPROC)             \
    X(glGetAttribLocation, PFNGLGETATTRIBLOCATIONPROC)               \
    X(glBindAttribLocation, PFNGLBINDATTRIBLOCATIONPROC)             \
    X(glBindFragDataLocation, PFNGLBINDFRAGDATALOCATIONPROC)         \
    X(glGetUniformBlockIndex, PFNGLGETUNIFORMBLOCKINDEXPROC)         \
    X(glUniformBlockBinding, PFNGLUNIFORMBLOCKBINDINGPROC)           \
    X(glUniform1i, PFNGLUNIFORM1IPROC)                               \
    X(glUniform2i, PFNGLUNIFORM2IPROC)                               \
    X(glUniform3i, PFNGLUNIFORM3IPROC)                               \
    X(glUniform1iv, PFNGLUNIFORM1IVPROC)                             \
    X(glUniform1f, PFNGLUNIFORM1FPROC)                               \
    X(glUniform2f, PFNGLUNIFORM2FPROC)                               \
    X(glUniform3f, PFNGLUNIFORM3FPROC)                               \
    X(glUniform4f, PFNGLUNIFORM4FPROC)                               \
    X(glUniform1fv, PFNGLUNIFORM1FVPROC)                             \
    X(glUniform2fv, PFNGLUNIFORM2FVPROC)                             \
    X(glUniform3fv, PFNGLUNIFORM3FVPROC)                             \
    X(glUniform4fv, PFNGLUNIFORM4FVPROC)                             \
    X(glUniformMatrix3fv, PFNGLUNIFORMMATRIX3FVPROC)                 \
    X(glUniformMatrix4fv, PFNGLUNIFORMMATRIX4FVPROC)                 \
    /* buffers and vertex arrays */                                  \
    X(glGenBuffers, PFNGLGENBUFFERSPROC)                             \
    X(glDeleteBuffers, PFNGLDELETEBUFFERSPROC)                       \
    X(glBindBuffer, PFNGLBINDBUFFERPROC)                             \
    X(glBindBufferBase, PFNGLBINDBUFFERBASEPROC)                     \
    X(glBindBufferRange, PFNGLBINDBUFFERRANGEPROC)                   \
    X(glBufferData, PFNGLBUFFERDATAPROC)                             \
    X(glBufferSubData, PFNGLBUFFERSUBDATAPROC)                       \
    X(glGetBufferSubData, PFNGLGETBUFFERSUBDATAPROC)                 \
    X(glMapBufferRange, PFNGLMAPBUFFERRANGEPROC)                     \
    X(glUnmapBuffer, PFNGLUNMAPBUFFERPROC)                           \
    X(glGenVertexArrays, PFNGLGENVERTEXARRAYSPROC)                   \
    X(glDeleteVertexArrays, PFNGLDELETEVERTEXARRAYSPROC)             \
    X(glBindVertexArray, PFNGLBINDVERTEXARRAYPROC)                   \
    X(glEnableVertexAttribArray, PFNGLENABLEVERTEXATTRIBARRAYPROC)   \
    X(glDisableVertexAttribArray, PFNGLDISABLEVERTEXATTRIBARRAYPROC) \
    X(glVertexAttribPointer, PFNGLVERTEXATTRIBPOINTERPROC)           \
    X(glVertexAttribIPointer, PFNGLVERTEXATTRIBIPOINTERPROC)         \
    X(glDrawArrays, PFNGLDRAWARRAYSPROC)                             \
    X(glDrawArraysInstanced, PFNGLDRAWARRAYSINSTANCEDPROC)           \
    X(glDrawElements, PFNGLDRAWELEMENTSPROC)                         \
    /* textures and samplers */                                      \
    X(glGenTextures, PFNGLGENTEXTURESPROC)                           \
    X(glDeleteTextures, PFNGLDELETETEXTURESPROC)                     \
    X(glBindTexture, PFNGLBINDTEXTUREPROC)                           \
    X(glActiveTexture, PFNGLACTIVETEXTUREPROC)                       \
    X(glTexParameteri, PFNGLTEXPARAMETERIPROC)                       \
    X(glTexParameterf, PFNGLTEXPARAMETERFPROC)                       \
    X(glTexParameterfv, PFNGLTEXPARAMETERFVPROC)                     \
    X(glTexImage1D, PFNGLTEXIMAGE1DPROC)                             \
    X(glTexImage2D, PFNGLTEXIMAGE2DPROC)                             \
    X(glTexImage3D, PFNGLTEXIMAGE3DPROC)                             \
    X(glTexSubImage1D, PFNGLTEXSUBIMAGE1DPROC)                       \
    X(glTexSubImage2D, PFNGLTEXSUBIMAGE2DPROC)                       \
    X(glTexSubImage3D, PFNGLTEXSUBIMAGE3DPROC)                       \
    X(glTexStorage1D, PFNGLTEXSTORAGE1DPROC)                         \
    X(glTexStorage2D, PFNGLTEXSTORAGE2DPROC)                         \
    X(glTexStorage3D, PFNGLTEXSTORAGE3DPROC)                         \
    X(glGetTexImage, PFNGLGETTEXIMAGEPROC)                           \
    X(glGenerateMipmap, PFNGLGENERATEMIPMAPPROC)                     \
    X(glGenSamplers, PFNGLGENSAMPLERSPROC)                           \
    X(glDeleteSamplers, PFNGLDELETESAMPLERSPROC)                     \
    X(glBindSampler, PFNGLBINDSAMPLERPROC)                           \
    X(glSamplerParameteri, PFNGLSAMPLERPARAMETERIPROC)               \
    X(glSamplerParameterfv, PFNGLSAMPLERPARAMETERFVPROC)             \
    X(glBindImageTexture, PFNGLBINDIMAGETEXTUREPROC)                 \
    /* framebuffers and renderbuffers */                             \
    X(glGenFramebuffers, PFNGLGENFRAMEBUFFERSPROC)                   \
    X(glDeleteFramebuffers, PFNGLDELETEFRAMEBUFFERSPROC)             \
    X(glBindFramebuffer, PFNGLBINDFRAMEBUFFERPROC)                   \
    X(glFramebufferTexture, PFNGLFRAMEBUFFERTEXTUREPROC)             \
    X(glFramebufferTexture2D, PFNGLFRAMEBUFFERTEXTURE2DPROC)         \
    X(glFramebufferRenderbuffer, PFNGLFRAMEBUFFERRENDERBUFFERPROC)   \
    X(glCheckFramebufferStatus, PFNGLCHECKFRAMEBUFFERSTATUSPROC)     \
    X(glBlitFramebuffer, PFNGLBLITFRAMEBUFFERPROC)                   \
    X(glGenRenderbuffers, PFNGLGENRENDERBUFFERSPROC)                 \
    X(glDeleteRenderbuffers, PFNGLDELETERENDERBUFFERSPROC)           \
    X(glBindRenderbuffer, PFNGLBINDRENDERBUFFERPROC)                 \
    X(glRenderbufferStorage, PFNGLRENDERBUFFERSTORAGEPROC)           \
    /* compute, synchronisation and timer queries */                 \
    X(glDispatchCompute, PFNGLDISPATCHCOMPUTEPROC)                   \
    X(glMemoryBarrier, PFNGLMEMORYBARRIERPROC)                       \
    X(glFenceSync, PFNGLFENCESYNCPROC)                               \
    X(glClientWaitSync, PFNGLCLIENTWAITSYNCPROC)                     \
    X(glDeleteSync, PFNGLDELETESYNCPROC)                             \
    X(glGenQueries, PFNGLGENQUERIESPROC)                             \
    X(glDeleteQueries, PFNGLDELETEQUERIESPROC)                       \
    X(glBeginQuery, PFNGLBEGINQUERYPROC)                             \
    X(glEndQuery, PFNGLENDQUERYPROC)                                 \
    X(glQueryCounter, PFNGLQUERYCOUNTERPROC)                         \
    X(glGetQueryObjectui64v, PFNGLGETQUERYOBJECTUI64VPROC)

// Entry points that may be absent (left null): debug output, core since 4.3 but the one group
// a caller can do without.
#define TRACEVOL_GL_OPTIONAL_FUNCTIONS(X)                    \
    X(glDebugMessageCallback, PFNGLDEBUGMESSAGECALLBACKPROC) \
    X(glDebugMessageControl, PFNGLDEBUGMESSAGECONTROLPROC)   \
    X(glDebugMessageInsert, PFNGLDEBUGMESSAGEINSERTPROC)     \
    X(glGetDebugMessageLog, PFNGLGETDEBUGMESSAGELOGPROC)     \
    X(glObjectLabel, PFNGLOBJECTLABELPROC)                   \
    X(glPushDebugGroup, PFNGLPUSHDEBUGGROUPPROC)             \
    X(glPopDebugGroup, PFNGLPOPDEBUGGROUPPROC)

namespace tracevol {

// A generic entry point as GetProcAddress returns it.
using GlProc = void (*)();
using GlProcLoader = std::function<GlProc(const char* name)>;

// Called as `gl.glDrawArrays(GL_TRIANGLES, 0, 3)`. Valid only on the thread where its context
// is current: the pointers dispatch through the calling thread's current context.
struct GlFunctions {
#define TRACEVOL_GL_MEMBER(name, type) type name = nullptr;
    TRACEVOL_GL_REQUIRED_FUNCTIONS(TRACEVOL_GL_MEMBER)
    TRACEVOL_GL_OPTIONAL_FUNCTIONS(TRACEVOL_GL_MEMBER)
#undef TRACEVOL_GL_MEMBER
};

// Fills the table through `loader`. A required function it cannot give throws
// Error(Unsupported, context, "...glTexStorage3D...").
GlFunctions load_gl_functions(const GlProcLoader& loader, const std::string& context);

// "GL_INVALID_OPERATION", "GL_OUT_OF_MEMORY", ... or "GL error 0x...".
std::string gl_error_name(GLenum error);

// Drains glGetError; if any error was pending, throws Error(Internal, where, "GL_INVALID_ENUM,
// ..."). Call after a group of GL calls, not after every one (each call is a round trip).
void check_gl_error(const GlFunctions& gl, std::string_view where);

}  // namespace tracevol
