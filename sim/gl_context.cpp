#include "sim/gl_context.hpp"

// GL/osmesa.h includes GL/gl.h, whose declarations agree with GL/glcorearb.h's; no GL function
// is called through them (libGL is not linked): all go through the GlFunctions table.
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/osmesa.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <sstream>
#include <string>

#include "core/check.hpp"

namespace noctua::sim {
namespace {

constexpr int kMinMajor = 4;
constexpr int kMinMinor = 5;
constexpr int kMaxThreads = 32;  // llvmpipe's LP_MAX_THREADS in Mesa 22.3.
constexpr int kChannels = 3;

std::string GlErrorName(GLenum error) {
  switch (error) {
    case GL_NO_ERROR:
      return "GL_NO_ERROR";
    case GL_INVALID_ENUM:
      return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE:
      return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION:
      return "GL_INVALID_OPERATION";
    case GL_INVALID_FRAMEBUFFER_OPERATION:
      return "GL_INVALID_FRAMEBUFFER_OPERATION";
    case GL_OUT_OF_MEMORY:
      return "GL_OUT_OF_MEMORY";
    case GL_STACK_UNDERFLOW:
      return "GL_STACK_UNDERFLOW";
    case GL_STACK_OVERFLOW:
      return "GL_STACK_OVERFLOW";
    default: {
      std::ostringstream s;
      s << "GL error 0x" << std::hex << error;
      return s.str();
    }
  }
}

std::string EglErrorName(EGLint error) {
  switch (error) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_CURRENT_SURFACE:
      return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_NATIVE_PIXMAP:
      return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW:
      return "EGL_BAD_NATIVE_WINDOW";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE:
      return "EGL_BAD_SURFACE";
    case EGL_CONTEXT_LOST:
      return "EGL_CONTEXT_LOST";
    default: {
      std::ostringstream s;
      s << "EGL error 0x" << std::hex << error;
      return s.str();
    }
  }
}

// True when the space-separated extension list has the extension called name.
bool HasExtension(const char* list, std::string_view name) {
  if (list == nullptr) return false;
  std::string_view rest(list);
  while (!rest.empty()) {
    const size_t end = rest.find(' ');
    if (rest.substr(0, end) == name) return true;
    if (end == std::string_view::npos) break;
    rest.remove_prefix(end + 1);
  }
  return false;
}

// Sets LP_NUM_THREADS to threads unless the environment already sets it; returns the value in
// effect (-1 when the environment's value is not a number, which llvmpipe reads as 0).
int ApplyThreads(int threads) {
  static std::mutex mutex;
  const std::lock_guard<std::mutex> lock(mutex);
  const char* env = std::getenv("LP_NUM_THREADS");
  if (env == nullptr || *env == '\0') {
    NOCTUA_DEMAND(setenv("LP_NUM_THREADS", std::to_string(threads).c_str(), 1) == 0);
    return threads;
  }
  char* end = nullptr;
  errno = 0;
  const long value = std::strtol(env, &end, 0);
  if (errno != 0 || end == env || *end != '\0' || value < 0 || value > 1024) return -1;
  return static_cast<int>(value);
}

// The GL version of the context current on this thread, read through get_proc ("none" when
// glGetString is missing or returns nothing).
template <typename GetProcFn>
std::string CurrentVersion(GetProcFn get_proc) {
  const auto get_string = reinterpret_cast<PFNGLGETSTRINGPROC>(get_proc("glGetString"));
  if (get_string == nullptr) return "none";
  const auto* version = reinterpret_cast<const char*>(get_string(GL_VERSION));
  return version == nullptr ? std::string("none") : std::string(version);
}

// ---------------------------------------------------------------------------------------------
// OSMesa

// Releases the context from the thread if it is current there, then destroys it.
struct OsMesaDeleter {
  void operator()(osmesa_context* context) const {
    if (OSMesaGetCurrentContext() == context) OSMesaMakeCurrent(nullptr, nullptr, GL_FLOAT, 0, 0);
    OSMesaDestroyContext(context);
  }
};
using OsMesaHandle = std::unique_ptr<osmesa_context, OsMesaDeleter>;

GlProc OsMesaProc(const char* name) { return OSMesaGetProcAddress(name); }

OsMesaHandle OsMesaCreate(int profile, int major, int minor) {
  const int attribs[] = {OSMESA_FORMAT,
                         OSMESA_RGBA,
                         OSMESA_DEPTH_BITS,
                         0,
                         OSMESA_STENCIL_BITS,
                         0,
                         OSMESA_ACCUM_BITS,
                         0,
                         OSMESA_PROFILE,
                         profile,
                         OSMESA_CONTEXT_MAJOR_VERSION,
                         major,
                         OSMESA_CONTEXT_MINOR_VERSION,
                         minor,
                         0};
  return OsMesaHandle(OSMesaCreateContextAttribs(attribs, nullptr));
}

// What OSMesa offers when a 4.5 core context cannot be made: the version of the highest core
// context, else of a compatibility one, else "no context at all".
std::string OsMesaOffered() {
  for (const int profile : {OSMESA_CORE_PROFILE, OSMESA_COMPAT_PROFILE}) {
    const OsMesaHandle probe =
        profile == OSMESA_CORE_PROFILE ? OsMesaCreate(profile, 3, 2) : OsMesaCreate(profile, 1, 0);
    if (probe == nullptr) continue;
    float pixel[4] = {0, 0, 0, 0};
    if (OSMesaMakeCurrent(probe.get(), pixel, GL_FLOAT, 1, 1) == GL_FALSE) continue;
    std::string version = CurrentVersion(OsMesaProc);
    OSMesaMakeCurrent(nullptr, nullptr, GL_FLOAT, 0, 0);
    return profile == OSMESA_CORE_PROFILE ? version : version + ", compatibility profile only";
  }
  return "no context at all";
}

class OsMesaContext final : public GlContext {
 public:
  OsMesaContext(int width, int height, int threads)
      : context_(OsMesaCreate(OSMESA_CORE_PROFILE, kMinMajor, kMinMinor)) {
    NOCTUA_THROW_UNLESS(context_ != nullptr, "OSMesa: GL " << kMinMajor << "." << kMinMinor
                                                           << " core context not available (got "
                                                           << OsMesaOffered() << ")");
    MakeCurrent();
    Initialize(width, height, threads);
  }
  ~OsMesaContext() override = default;
  OsMesaContext(const OsMesaContext&) = delete;
  OsMesaContext& operator=(const OsMesaContext&) = delete;

  GlBackend backend() const override { return GlBackend::kOsMesa; }
  GlProc GetProc(const char* name) const override { return OsMesaProc(name); }
  void MakeCurrent() override {
    NOCTUA_THROW_UNLESS(
        OSMesaMakeCurrent(context_.get(), buffer_, GL_FLOAT, 1, 1) == GL_TRUE,
        "OSMesa: OSMesaMakeCurrent failed for the context's 1 x 1 float RGBA buffer");
  }

 private:
  OsMesaHandle context_;
  // OSMesa needs a buffer to make a context current: the default framebuffer is this one float
  // RGBA pixel, and frames are rendered into FloatTargets.
  float buffer_[4] = {0.0f, 0.0f, 0.0f, 0.0f};
};

// ---------------------------------------------------------------------------------------------
// EGL surfaceless

// The surfaceless display, initialised by the first EglContext of the process and kept until
// exit: terminating it would unload the driver (and leak what Mesa 22.3 does not free then) only
// for the next context to load it again. Throws with the reason when EGL cannot give one.
EGLDisplay SurfacelessDisplay() {
  static std::mutex mutex;
  static EGLDisplay display = EGL_NO_DISPLAY;
  const std::lock_guard<std::mutex> lock(mutex);
  if (display != EGL_NO_DISPLAY) return display;
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  NOCTUA_THROW_UNLESS(HasExtension(client, "EGL_EXT_platform_base") &&
                          HasExtension(client, "EGL_MESA_platform_surfaceless"),
                      "EGL: no surfaceless platform (client extensions lack EGL_EXT_platform_base "
                      "or EGL_MESA_platform_surfaceless; is Mesa's libegl-mesa0 installed?)");
  const auto get_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  NOCTUA_THROW_UNLESS(get_display != nullptr, "EGL: eglGetPlatformDisplayEXT not found");
  const EGLDisplay candidate =
      get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  NOCTUA_THROW_UNLESS(candidate != EGL_NO_DISPLAY,
                      "EGL: no surfaceless display (" << EglErrorName(eglGetError()) << ")");
  EGLint major = 0;
  EGLint minor = 0;
  NOCTUA_THROW_UNLESS(eglInitialize(candidate, &major, &minor) == EGL_TRUE,
                      "EGL: eglInitialize of the surfaceless display failed ("
                          << EglErrorName(eglGetError())
                          << "; is libgl1-mesa-dri, with swrast_dri.so, installed?)");
  display = candidate;
  return display;
}

GlProc EglProc(const char* name) { return eglGetProcAddress(name); }

// An EGL context of a display: released from the thread if current there, then destroyed.
class EglContextHandle {
 public:
  EglContextHandle(EGLDisplay display, EGLContext context) : display_(display), context_(context) {}
  ~EglContextHandle() {
    if (context_ == EGL_NO_CONTEXT) return;
    if (eglGetCurrentContext() == context_) {
      eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    }
    eglDestroyContext(display_, context_);
  }
  EglContextHandle(const EglContextHandle&) = delete;
  EglContextHandle& operator=(const EglContextHandle&) = delete;

  EGLContext get() const { return context_; }

 private:
  EGLDisplay display_;
  EGLContext context_;
};

class EglContext final : public GlContext {
 public:
  EglContext(int width, int height, int threads) : display_(SurfacelessDisplay()) {
    const EGLDisplay display = display_;
    const char* extensions = eglQueryString(display, EGL_EXTENSIONS);
    NOCTUA_THROW_UNLESS(HasExtension(extensions, "EGL_KHR_surfaceless_context"),
                        "EGL: the display lacks EGL_KHR_surfaceless_context");
    NOCTUA_THROW_UNLESS(HasExtension(extensions, "EGL_KHR_create_context"),
                        "EGL: the display lacks EGL_KHR_create_context (GL version and profile)");
    NOCTUA_THROW_UNLESS(
        eglBindAPI(EGL_OPENGL_API) == EGL_TRUE,
        "EGL: desktop OpenGL not supported (eglBindAPI: " << EglErrorName(eglGetError()) << ")");
    EGLConfig config = EGL_NO_CONFIG_KHR;
    if (!HasExtension(extensions, "EGL_KHR_no_config_context")) {
      const EGLint wanted[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, 0, EGL_NONE};
      EGLint count = 0;
      NOCTUA_THROW_UNLESS(
          eglChooseConfig(display, wanted, &config, 1, &count) == EGL_TRUE && count > 0,
          "EGL: no config renders desktop OpenGL (" << EglErrorName(eglGetError()) << ")");
    }
    context_ = std::make_unique<EglContextHandle>(
        display, CreateCore(display, config, kMinMajor, kMinMinor));
    if (context_->get() == EGL_NO_CONTEXT) {
      const EGLint error = eglGetError();
      std::string offered = "no core context at all";
      const EglContextHandle probe(display, CreateCore(display, config, 3, 2));
      if (probe.get() != EGL_NO_CONTEXT &&
          eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, probe.get()) == EGL_TRUE) {
        offered = CurrentVersion(EglProc);
      }
      NOCTUA_THROW_UNLESS(false, "EGL: GL " << kMinMajor << "." << kMinMinor
                                            << " core context not available (eglCreateContext: "
                                            << EglErrorName(error) << "; got " << offered << ")");
    }
    MakeCurrent();
    Initialize(width, height, threads);
  }
  ~EglContext() override = default;
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  GlBackend backend() const override { return GlBackend::kEgl; }
  GlProc GetProc(const char* name) const override { return EglProc(name); }
  void MakeCurrent() override {
    NOCTUA_THROW_UNLESS(
        eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_->get()) == EGL_TRUE,
        "EGL: eglMakeCurrent without a surface failed (" << EglErrorName(eglGetError()) << ")");
  }

 private:
  static EGLContext CreateCore(EGLDisplay display, EGLConfig config, int major, int minor) {
    const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                              major,
                              EGL_CONTEXT_MINOR_VERSION,
                              minor,
                              EGL_CONTEXT_OPENGL_PROFILE_MASK,
                              EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                              EGL_NONE};
    return eglCreateContext(display, config, EGL_NO_CONTEXT, attribs);
  }

  EGLDisplay display_;
  std::unique_ptr<EglContextHandle> context_;
};

}  // namespace

std::string_view ToString(GlBackend backend) {
  switch (backend) {
    case GlBackend::kAuto:
      return "auto";
    case GlBackend::kOsMesa:
      return "osmesa";
    case GlBackend::kEgl:
      return "egl";
  }
  return "unknown";
}

GlBackend ParseGlBackend(std::string_view name) {
  for (const GlBackend b : {GlBackend::kAuto, GlBackend::kOsMesa, GlBackend::kEgl}) {
    if (name == ToString(b)) return b;
  }
  NOCTUA_THROW_UNLESS(false, "GL backend: expected one of auto, osmesa, egl; got '" << name << "'");
  return GlBackend::kAuto;
}

std::unique_ptr<GlContext> GlContext::Create(GlBackend backend, int width, int height,
                                             int threads) {
  NOCTUA_THROW_UNLESS(width > 0, "GlContext::Create: width must be > 0 pixels, got " << width);
  NOCTUA_THROW_UNLESS(height > 0, "GlContext::Create: height must be > 0 pixels, got " << height);
  NOCTUA_THROW_UNLESS(
      threads >= 0 && threads <= kMaxThreads,
      "GlContext::Create: threads must be in 0.." << kMaxThreads << ", got " << threads);
  const int effective_threads = ApplyThreads(threads);
  switch (backend) {
    case GlBackend::kOsMesa:
      return std::make_unique<OsMesaContext>(width, height, effective_threads);
    case GlBackend::kEgl:
      return std::make_unique<EglContext>(width, height, effective_threads);
    case GlBackend::kAuto:
      break;
  }
  std::string osmesa_error;
  try {
    return std::make_unique<OsMesaContext>(width, height, effective_threads);
  } catch (const Error& e) {
    osmesa_error = e.what();  // Falls back to EGL; both reasons are reported if it fails too.
  }
  try {
    return std::make_unique<EglContext>(width, height, effective_threads);
  } catch (const Error& e) {
    NOCTUA_THROW_UNLESS(false, "GL: no GL " << kMinMajor << "." << kMinMinor
                                            << " core context from any backend: " << osmesa_error
                                            << "; " << e.what());
  }
  return nullptr;
}

void GlContext::Initialize(int width, int height, int threads) {
  const std::string name = backend() == GlBackend::kOsMesa ? "OSMesa" : "EGL";
#define NOCTUA_GL_LOAD_(type, fn)                                              \
  gl_.fn = reinterpret_cast<type>(GetProc("gl" #fn));                          \
  NOCTUA_THROW_UNLESS(gl_.fn != nullptr, name << ": the GL entry point gl" #fn \
                                                 " is missing "                \
                                                 "(GL "                        \
                                              << kMinMajor << "." << kMinMinor \
                                              << " core needs it)");
  NOCTUA_GL_FUNCTIONS(NOCTUA_GL_LOAD_)
#undef NOCTUA_GL_LOAD_

  const auto* version = reinterpret_cast<const char*>(gl_.GetString(GL_VERSION));
  NOCTUA_THROW_UNLESS(version != nullptr,
                      name << ": glGetString(GL_VERSION) returned nothing: GL calls have no "
                              "effect (is libGL linked, or loaded, before the backend?)");
  version_ = version;
  const auto* renderer = reinterpret_cast<const char*>(gl_.GetString(GL_RENDERER));
  renderer_ = renderer == nullptr ? "" : renderer;
  GLint major = 0;
  GLint minor = 0;
  GLint profile = 0;
  gl_.GetIntegerv(GL_MAJOR_VERSION, &major);
  gl_.GetIntegerv(GL_MINOR_VERSION, &minor);
  gl_.GetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
  NOCTUA_THROW_UNLESS(major > kMinMajor || (major == kMinMajor && minor >= kMinMinor),
                      name << ": GL " << kMinMajor << "." << kMinMinor
                           << " core context not available (got " << version_ << ")");
  NOCTUA_THROW_UNLESS((profile & GL_CONTEXT_CORE_PROFILE_BIT) != 0,
                      name << ": the context is not a core profile (got " << version_ << ")");

  GLint max_renderbuffer = 0;
  GLint max_viewport[2] = {0, 0};
  GLint max_draw_buffers = 0;
  GLint max_attachments = 0;
  gl_.GetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_renderbuffer);
  gl_.GetIntegerv(GL_MAX_VIEWPORT_DIMS, max_viewport);
  gl_.GetIntegerv(GL_MAX_DRAW_BUFFERS, &max_draw_buffers);
  gl_.GetIntegerv(GL_MAX_COLOR_ATTACHMENTS, &max_attachments);
  CheckError(name + ": reading the context's limits");
  NOCTUA_THROW_UNLESS(max_draw_buffers >= kChannels && max_attachments >= kChannels,
                      name << ": " << kChannels << " colour attachments needed, the context has "
                           << std::min(max_draw_buffers, max_attachments));
  const GLint max_width = std::min(max_renderbuffer, max_viewport[0]);
  const GLint max_height = std::min(max_renderbuffer, max_viewport[1]);
  NOCTUA_THROW_UNLESS(width <= max_width, name << ": width must be at most " << max_width
                                               << " pixels here, got " << width);
  NOCTUA_THROW_UNLESS(height <= max_height, name << ": height must be at most " << max_height
                                                 << " pixels here, got " << height);
  width_ = width;
  height_ = height;
  threads_ = threads;
}

void GlContext::CheckError(std::string_view where) const {
  GLenum first = gl_.GetError();
  if (first == GL_NO_ERROR) return;
  // Drain the other pending flags (bounded: without a current context GetError may not clear).
  for (int i = 0; i < 16 && gl_.GetError() != GL_NO_ERROR; ++i) {
  }
  NOCTUA_THROW_UNLESS(false, where << ": " << GlErrorName(first));
}

// ---------------------------------------------------------------------------------------------
// FloatTarget

FloatTarget::FloatTarget(const GlContext& context)
    : FloatTarget(context, context.width(), context.height()) {}

FloatTarget::FloatTarget(const GlContext& context, int width, int height)
    : context_(context), width_(width), height_(height) {
  const GlFunctions& gl = context.gl();
  GLint max_size = 0;
  gl.GetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_size);
  NOCTUA_THROW_UNLESS(width >= 1 && width <= max_size,
                      "FloatTarget: width must be in 1.." << max_size << " pixels, got " << width);
  NOCTUA_THROW_UNLESS(height >= 1 && height <= max_size, "FloatTarget: height must be in 1.."
                                                             << max_size << " pixels, got "
                                                             << height);
  GLint previous = 0;
  gl.GetIntegerv(GL_FRAMEBUFFER_BINDING, &previous);
  gl.GenFramebuffers(1, &framebuffer_);
  gl.GenRenderbuffers(kChannels, colour_);
  gl.GenRenderbuffers(1, &depth_buffer_);
  gl.BindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  const GLenum formats[kChannels] = {GL_R32F, GL_R32F, GL_R32UI};
  for (int i = 0; i < kChannels; ++i) {
    gl.BindRenderbuffer(GL_RENDERBUFFER, colour_[i]);
    gl.RenderbufferStorage(GL_RENDERBUFFER, formats[i], width, height);
    gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0 + static_cast<GLenum>(i),
                               GL_RENDERBUFFER, colour_[i]);
  }
  gl.BindRenderbuffer(GL_RENDERBUFFER, depth_buffer_);
  gl.RenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, width, height);
  gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_buffer_);
  gl.BindRenderbuffer(GL_RENDERBUFFER, 0);
  const GLenum status = gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
  const GLenum error = gl.GetError();
  gl.BindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(previous));
  if (status != GL_FRAMEBUFFER_COMPLETE || error != GL_NO_ERROR) {
    gl.DeleteFramebuffers(1, &framebuffer_);
    gl.DeleteRenderbuffers(kChannels, colour_);
    gl.DeleteRenderbuffers(1, &depth_buffer_);
    NOCTUA_THROW_UNLESS(false, "FloatTarget: a "
                                   << width << " x " << height
                                   << " R32F/R32F/R32UI + DEPTH32F framebuffer is "
                                   << (error != GL_NO_ERROR ? GlErrorName(error) : "incomplete")
                                   << " (status 0x" << std::hex << status << ")");
  }
  scratch_.resize(static_cast<size_t>(width) * static_cast<size_t>(height));
}

FloatTarget::~FloatTarget() {
  const GlFunctions& gl = context_.gl();
  gl.DeleteFramebuffers(1, &framebuffer_);
  gl.DeleteRenderbuffers(kChannels, colour_);
  gl.DeleteRenderbuffers(1, &depth_buffer_);
}

void FloatTarget::Bind() const {
  const GlFunctions& gl = context_.gl();
  gl.BindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  const GLenum buffers[kChannels] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1,
                                     GL_COLOR_ATTACHMENT2};
  gl.DrawBuffers(kChannels, buffers);
  gl.Viewport(0, 0, width_, height_);
}

void FloatTarget::Clear(float luminance_lux, float depth, uint32_t object_id,
                        float depth_buffer) const {
  const GlFunctions& gl = context_.gl();
  Bind();
  gl.ClearBufferfv(GL_COLOR, 0, &luminance_lux);
  gl.ClearBufferfv(GL_COLOR, 1, &depth);
  const GLuint id[4] = {object_id, 0, 0, 0};
  gl.ClearBufferuiv(GL_COLOR, 2, id);
  gl.ClearBufferfv(GL_DEPTH, 0, &depth_buffer);
}

void FloatTarget::ReadRows(TargetChannel channel, GLenum format, GLenum type, void* out) {
  const GlFunctions& gl = context_.gl();
  gl.BindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
  gl.BindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  gl.ReadBuffer(GL_COLOR_ATTACHMENT0 + static_cast<GLenum>(channel));
  gl.PixelStorei(GL_PACK_ALIGNMENT, 4);
  gl.PixelStorei(GL_PACK_ROW_LENGTH, 0);
  gl.PixelStorei(GL_PACK_SKIP_ROWS, 0);
  gl.PixelStorei(GL_PACK_SKIP_PIXELS, 0);
  gl.ReadPixels(0, 0, width_, height_, format, type, scratch_.data());
  context_.CheckError("FloatTarget: glReadPixels");
  // GL's row 0 is the bottom of the image; the image's row 0 is its top.
  const size_t row = static_cast<size_t>(width_);
  auto* dst = static_cast<unsigned char*>(out);
  for (size_t y = 0; y < static_cast<size_t>(height_); ++y) {
    const size_t src_row = static_cast<size_t>(height_) - 1 - y;
    std::memcpy(dst + y * row * sizeof(uint32_t), scratch_.data() + src_row * row,
                row * sizeof(uint32_t));
  }
}

void FloatTarget::ReadChannel(TargetChannel channel, std::span<float> out) {
  NOCTUA_THROW_UNLESS(channel == TargetChannel::kLuminance || channel == TargetChannel::kDepth,
                      "FloatTarget::ReadChannel: channel must be kLuminance or kDepth (object "
                      "ids are read with ReadObjectIds)");
  NOCTUA_THROW_UNLESS(out.size() == scratch_.size(), "FloatTarget::ReadChannel: out must hold "
                                                         << scratch_.size() << " values, got "
                                                         << out.size());
  static_assert(sizeof(float) == sizeof(uint32_t));
  ReadRows(channel, GL_RED, GL_FLOAT, out.data());
}

void FloatTarget::ReadObjectIds(std::span<uint32_t> out) {
  NOCTUA_THROW_UNLESS(out.size() == scratch_.size(), "FloatTarget::ReadObjectIds: out must hold "
                                                         << scratch_.size() << " values, got "
                                                         << out.size());
  ReadRows(TargetChannel::kObjectId, GL_RED_INTEGER, GL_UNSIGNED_INT, out.data());
}

std::vector<float> FloatTarget::ReadLuminance() {
  std::vector<float> out(scratch_.size());
  ReadChannel(TargetChannel::kLuminance, out);
  return out;
}

std::vector<float> FloatTarget::ReadDepth() {
  std::vector<float> out(scratch_.size());
  ReadChannel(TargetChannel::kDepth, out);
  return out;
}

}  // namespace noctua::sim
