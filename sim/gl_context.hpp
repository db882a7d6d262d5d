#pragma once
/// Off-screen OpenGL 4.5 core contexts for the night renderer, and a float render target.
///
/// Two backends sit behind one interface, chosen at run time: OSMesa (Debian's libosmesa6, gone
/// from Mesa 25.1 on) and EGL on the surfaceless Mesa platform (EGL_MESA_platform_surfaceless,
/// EGL_KHR_surfaceless_context). Only libOSMesa and libEGL are linked, never libGL (a libGL
/// linked before libOSMesa turns every GL call into a silent no-op): every GL entry point is
/// fetched from the backend that made the context, into a GlFunctions table.
///
/// A frame is rendered into a FloatTarget: 32-bit float colour attachments read back with
/// GL_FLOAT, so the night's dynamic range (1e-4 lux to thousands of lux) is never squeezed into
/// 8 bits.
///
/// Threads: Mesa's llvmpipe rasterises on LP_NUM_THREADS threads (default: one per core). Create()
/// sets LP_NUM_THREADS from its `threads` argument when the environment does not already set it,
/// so that a sweep of one process per core does not run cores x cores threads. llvmpipe reads it
/// once per backend, when the backend's screen is made by the first context of the process (the
/// OSMesa screen and the EGL display are then kept until exit), so the first context fixes it;
/// threads() reports the value in effect. Mesa's shader disk cache is left as Mesa sets it: on,
/// under $XDG_CACHE_HOME (or ~/.cache)/mesa_shader_cache, so that only the first run on a machine
/// pays llvmpipe's compile of the renderer's shaders (about 1 s); MESA_SHADER_CACHE_DISABLE=true
/// turns it off. The first Create() sets LP_NUM_THREADS, so it must run before other threads
/// start. One renderer per process; a
/// context is used from the thread that made it current.

#include <GL/glcorearb.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace noctua::sim {

/// Which off-screen GL implementation makes the context.
enum class GlBackend {
  kAuto,    ///< OSMesa when it gives a GL 4.5 core context, else EGL surfaceless.
  kOsMesa,  ///< OSMesaCreateContextAttribs with OSMESA_CORE_PROFILE 4.5.
  kEgl,     ///< eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA), no surface.
};

/// "auto", "osmesa" or "egl".
[[nodiscard]] std::string_view ToString(GlBackend backend);

/// Parses "auto", "osmesa" or "egl"; throws noctua::Error naming the accepted values otherwise.
[[nodiscard]] GlBackend ParseGlBackend(std::string_view name);

/// A generic GL entry point, as OSMesaGetProcAddress and eglGetProcAddress return it.
using GlProc = void (*)();

/// The GL 4.5 entry points the renderer uses: X(PFN type, name without the "gl" prefix).
#define NOCTUA_GL_FUNCTIONS(X)                                 \
  X(PFNGLGETSTRINGPROC, GetString)                             \
  X(PFNGLGETSTRINGIPROC, GetStringi)                           \
  X(PFNGLGETINTEGERVPROC, GetIntegerv)                         \
  X(PFNGLGETERRORPROC, GetError)                               \
  X(PFNGLFINISHPROC, Finish)                                   \
  X(PFNGLFLUSHPROC, Flush)                                     \
  X(PFNGLVIEWPORTPROC, Viewport)                               \
  X(PFNGLSCISSORPROC, Scissor)                                 \
  X(PFNGLENABLEPROC, Enable)                                   \
  X(PFNGLDISABLEPROC, Disable)                                 \
  X(PFNGLDEPTHFUNCPROC, DepthFunc)                             \
  X(PFNGLDEPTHMASKPROC, DepthMask)                             \
  X(PFNGLCULLFACEPROC, CullFace)                               \
  X(PFNGLFRONTFACEPROC, FrontFace)                             \
  X(PFNGLBLENDFUNCPROC, BlendFunc)                             \
  X(PFNGLBLENDEQUATIONPROC, BlendEquation)                     \
  X(PFNGLCLEARPROC, Clear)                                     \
  X(PFNGLCLEARCOLORPROC, ClearColor)                           \
  X(PFNGLCLEARDEPTHFPROC, ClearDepthf)                         \
  X(PFNGLCLEARBUFFERFVPROC, ClearBufferfv)                     \
  X(PFNGLCLEARBUFFERUIVPROC, ClearBufferuiv)                   \
  X(PFNGLCLEARBUFFERFIPROC, ClearBufferfi)                     \
  X(PFNGLPIXELSTOREIPROC, PixelStorei)                         \
  X(PFNGLREADBUFFERPROC, ReadBuffer)                           \
  X(PFNGLREADPIXELSPROC, ReadPixels)                           \
  X(PFNGLDRAWBUFFERSPROC, DrawBuffers)                         \
  X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)                 \
  X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)           \
  X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)                 \
  X(PFNGLFRAMEBUFFERRENDERBUFFERPROC, FramebufferRenderbuffer) \
  X(PFNGLFRAMEBUFFERTEXTURE2DPROC, FramebufferTexture2D)       \
  X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus)   \
  X(PFNGLGENRENDERBUFFERSPROC, GenRenderbuffers)               \
  X(PFNGLDELETERENDERBUFFERSPROC, DeleteRenderbuffers)         \
  X(PFNGLBINDRENDERBUFFERPROC, BindRenderbuffer)               \
  X(PFNGLRENDERBUFFERSTORAGEPROC, RenderbufferStorage)         \
  X(PFNGLGENTEXTURESPROC, GenTextures)                         \
  X(PFNGLDELETETEXTURESPROC, DeleteTextures)                   \
  X(PFNGLBINDTEXTUREPROC, BindTexture)                         \
  X(PFNGLACTIVETEXTUREPROC, ActiveTexture)                     \
  X(PFNGLTEXIMAGE2DPROC, TexImage2D)                           \
  X(PFNGLTEXSUBIMAGE2DPROC, TexSubImage2D)                     \
  X(PFNGLTEXIMAGE3DPROC, TexImage3D)                           \
  X(PFNGLTEXPARAMETERIPROC, TexParameteri)                     \
  X(PFNGLCREATESHADERPROC, CreateShader)                       \
  X(PFNGLSHADERSOURCEPROC, ShaderSource)                       \
  X(PFNGLCOMPILESHADERPROC, CompileShader)                     \
  X(PFNGLGETSHADERIVPROC, GetShaderiv)                         \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)               \
  X(PFNGLDELETESHADERPROC, DeleteShader)                       \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram)                     \
  X(PFNGLATTACHSHADERPROC, AttachShader)                       \
  X(PFNGLDETACHSHADERPROC, DetachShader)                       \
  X(PFNGLLINKPROGRAMPROC, LinkProgram)                         \
  X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                       \
  X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)             \
  X(PFNGLUSEPROGRAMPROC, UseProgram)                           \
  X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                     \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)           \
  X(PFNGLUNIFORM1IPROC, Uniform1i)                             \
  X(PFNGLUNIFORM1UIPROC, Uniform1ui)                           \
  X(PFNGLUNIFORM1FPROC, Uniform1f)                             \
  X(PFNGLUNIFORM2FPROC, Uniform2f)                             \
  X(PFNGLUNIFORM3FPROC, Uniform3f)                             \
  X(PFNGLUNIFORM4FPROC, Uniform4f)                             \
  X(PFNGLUNIFORM3FVPROC, Uniform3fv)                           \
  X(PFNGLUNIFORM4FVPROC, Uniform4fv)                           \
  X(PFNGLUNIFORMMATRIX3FVPROC, UniformMatrix3fv)               \
  X(PFNGLUNIFORMMATRIX4FVPROC, UniformMatrix4fv)               \
  X(PFNGLGETUNIFORMBLOCKINDEXPROC, GetUniformBlockIndex)       \
  X(PFNGLUNIFORMBLOCKBINDINGPROC, UniformBlockBinding)         \
  X(PFNGLGENBUFFERSPROC, GenBuffers)                           \
  X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                     \
  X(PFNGLBINDBUFFERPROC, BindBuffer)                           \
  X(PFNGLBINDBUFFERBASEPROC, BindBufferBase)                   \
  X(PFNGLBUFFERDATAPROC, BufferData)                           \
  X(PFNGLBUFFERSUBDATAPROC, BufferSubData)                     \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                 \
  X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)           \
  X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                 \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray) \
  X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)         \
  X(PFNGLVERTEXATTRIBIPOINTERPROC, VertexAttribIPointer)       \
  X(PFNGLVERTEXATTRIBDIVISORPROC, VertexAttribDivisor)         \
  X(PFNGLDRAWARRAYSPROC, DrawArrays)                           \
  X(PFNGLDRAWELEMENTSPROC, DrawElements)                       \
  X(PFNGLDRAWARRAYSINSTANCEDPROC, DrawArraysInstanced)         \
  X(PFNGLDRAWELEMENTSINSTANCEDPROC, DrawElementsInstanced)

/// GL entry points of one context, loaded through its backend; call them while it is current.
struct GlFunctions {
#define NOCTUA_GL_DECLARE_(type, name) type name = nullptr;
  NOCTUA_GL_FUNCTIONS(NOCTUA_GL_DECLARE_)
#undef NOCTUA_GL_DECLARE_
};

/// An off-screen GL 4.5 core context, current on the creating thread once Create() returns.
class GlContext {
 public:
  /// Makes a GL 4.5 core context with the backend asked for (kAuto: OSMesa, then EGL).
  ///
  /// width and height (pixels, > 0) are the frame size the context renders (FloatTarget's
  /// default); they are checked against the implementation's limits here, so that a frame too
  /// large fails at start-up. The default framebuffer is not used for frames (OSMesa's is 1 x 1,
  /// EGL has none). The new context is current on return; after a failed Create() no context may
  /// be current on the calling thread (call MakeCurrent() on an older one to go on with it).
  /// threads (0 to 32) is LP_NUM_THREADS for llvmpipe unless the environment sets it (0:
  /// rasterise on the calling thread). Throws noctua::Error naming the backend and the reason
  /// when no context can be made (kAuto: the reasons of both backends).
  [[nodiscard]] static std::unique_ptr<GlContext> Create(GlBackend backend, int width, int height,
                                                         int threads = 1);

  virtual ~GlContext() = default;
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  /// kOsMesa or kEgl: the backend that made this context.
  [[nodiscard]] virtual GlBackend backend() const = 0;
  /// The entry point called name ("glClear") from the backend; nullptr when it has none.
  [[nodiscard]] virtual GlProc GetProc(const char* name) const = 0;
  /// Makes this context current on the calling thread; throws noctua::Error when it cannot.
  virtual void MakeCurrent() = 0;

  /// The GL entry points, loaded at creation (all present, or Create() threw).
  [[nodiscard]] const GlFunctions& gl() const { return gl_; }
  /// GL_VERSION, e.g. "4.5 (Core Profile) Mesa 22.3.6".
  [[nodiscard]] const std::string& version() const { return version_; }
  /// GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  [[nodiscard]] const std::string& renderer() const { return renderer_; }
  /// The frame size given to Create().
  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }
  /// LP_NUM_THREADS in effect when the context was made (as set by the caller's environment or
  /// from Create()'s threads argument); -1 when the environment's value is not a number.
  [[nodiscard]] int threads() const { return threads_; }

  /// Throws noctua::Error naming where and the GL error (GL_INVALID_OPERATION, ...) when
  /// glGetError reports one; clears all pending errors.
  void CheckError(std::string_view where) const;

 protected:
  GlContext() = default;
  /// Loads the function table through GetProc, checks GL >= 4.5 core and the frame size against
  /// the limits, and fills version(), renderer(), width(), height(), threads(); the backend's
  /// constructor calls it once the context is current.
  void Initialize(int width, int height, int threads);

 private:
  GlFunctions gl_;
  std::string version_;
  std::string renderer_;
  int width_ = 0;
  int height_ = 0;
  int threads_ = 0;
};

/// The channels of a FloatTarget, by colour attachment (and fragment output location).
enum class TargetChannel : int {
  kLuminance = 0,  ///< R32F: illuminance at the pixel, lux.
  kDepth = 1,      ///< R32F: depth written by the shader (the renderer's choice, e.g. metres).
  kObjectId = 2,   ///< R32UI: id of the object seen at the pixel.
};

/// A framebuffer of float channels (see TargetChannel) and a 32-bit float depth buffer.
///
/// Fragment shaders write `layout(location = 0) out float`, `location = 1) out float` and
/// `location = 2) out uint`. Read-backs are row-major with row 0 at the top of the image (GL's
/// last row), so pixel (x, y) with y down is at index y * width + x, as in the event contract.
/// The GlContext must outlive the target and be current when it is used.
class FloatTarget {
 public:
  /// A target of width x height pixels (each in 1 .. the implementation's limit).
  FloatTarget(const GlContext& context, int width, int height);
  /// A target of the context's frame size.
  explicit FloatTarget(const GlContext& context);
  ~FloatTarget();
  FloatTarget(const FloatTarget&) = delete;
  FloatTarget& operator=(const FloatTarget&) = delete;

  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }
  /// The GL framebuffer name, for binding by hand.
  [[nodiscard]] GLuint framebuffer() const { return framebuffer_; }

  /// Binds the framebuffer with all three draw buffers and sets the viewport to the target.
  void Bind() const;
  /// Binds, then clears luminance, depth channel and object id to the values given and the depth
  /// buffer to depth_buffer (1: far); like glClearBuffer, it honours the write masks.
  void Clear(float luminance_lux, float depth, uint32_t object_id, float depth_buffer = 1.0f) const;

  /// Reads a float channel (kLuminance or kDepth) into out (width * height values) with GL_FLOAT.
  void ReadChannel(TargetChannel channel, std::span<float> out);
  /// Reads the object ids into out (width * height values).
  void ReadObjectIds(std::span<uint32_t> out);
  /// The luminance channel, lux, as a new vector.
  [[nodiscard]] std::vector<float> ReadLuminance();
  /// The depth channel as a new vector.
  [[nodiscard]] std::vector<float> ReadDepth();

 private:
  void ReadRows(TargetChannel channel, GLenum format, GLenum type, void* out);

  const GlContext& context_;
  int width_ = 0;
  int height_ = 0;
  GLuint framebuffer_ = 0;
  GLuint colour_[3] = {0, 0, 0};
  GLuint depth_buffer_ = 0;
  std::vector<uint32_t> scratch_;  ///< One frame of 4-byte values, GL's bottom row first.
};

}  // namespace noctua::sim
