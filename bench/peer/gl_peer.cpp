#include "gl_peer.h"

#define GL_GLEXT_PROTOTYPES 1
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/glcorearb.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "scene/model.h"
#include "scene/texture.h"

namespace tr::peer {

namespace {

// SCENES.md's shading. Attributes use GL's default (perspective-correct) interpolation.
const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
uniform mat4 u_mvp;
uniform mat3 u_normal_matrix;
out vec3 v_normal;
out vec2 v_uv;
void main() {
  gl_Position = u_mvp * vec4(a_pos, 1.0);
  v_normal = u_normal_matrix * a_normal;  // world space
  v_uv = a_uv;
}
)";

const char* kFragmentShader = R"(#version 330 core
in vec3 v_normal;
in vec2 v_uv;
uniform vec3 u_light_dir;    // unit vector towards the light, world space
uniform vec3 u_light_scale;  // intensity * colour (0.8)
uniform vec3 u_ambient;      // 0.2
uniform vec3 u_base;         // untextured base colour
uniform bool u_textured;
uniform bool u_lit;
uniform sampler2D u_tex;     // nearest, repeat; rows uploaded bottom-up so v = 0 is the image's bottom row
out vec4 o_color;
void main() {
  vec3 base = u_textured ? texture(u_tex, v_uv).rgb : u_base;
  vec3 c = base;
  if (u_lit) {
    vec3 n = normalize(v_normal);
    float lambert = max(0.0, dot(n, u_light_dir));
    c = base * (u_ambient + u_light_scale * lambert);
  }
  // clamp, * 255, round to nearest: done here so the UNORM8 conversion is exact.
  o_color = vec4(floor(clamp(c, 0.0, 1.0) * 255.0 + 0.5) / 255.0, 1.0);
}
)";

bool has_word(const char* list, const char* word) {
  if (list == nullptr) return false;
  const std::size_t n = std::strlen(word);
  for (const char* p = list; (p = std::strstr(p, word)) != nullptr; p += n) {
    const bool start = p == list || p[-1] == ' ';
    const bool end = p[n] == '\0' || p[n] == ' ';
    if (start && end) return true;
  }
  return false;
}

unsigned compile(GLenum kind, const char* src, std::string* log) {
  const GLuint s = glCreateShader(kind);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char buf[2048] = {};
    glGetShaderInfoLog(s, sizeof buf - 1, nullptr, buf);
    *log = buf;
    glDeleteShader(s);
    return 0;
  }
  return s;
}

}  // namespace

void configure_llvmpipe_env(int threads) {
  if (threads > 0) setenv("LP_NUM_THREADS", std::to_string(threads).c_str(), 1);
  setenv("LIBGL_ALWAYS_SOFTWARE", "1", 0);
  setenv("GALLIUM_DRIVER", "llvmpipe", 0);
  setenv("EGL_PLATFORM", "surfaceless", 0);
}

std::unique_ptr<GlPeer> GlPeer::create(std::string* reason) {
  std::string local;
  if (reason == nullptr) reason = &local;
  std::unique_ptr<GlPeer> p(new GlPeer());
  if (!p->init(reason)) return nullptr;
  return p;
}

bool GlPeer::init(std::string* reason) {
  EGLDisplay dpy = EGL_NO_DISPLAY;
  const char* client_ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  auto get_platform_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_platform_display != nullptr && has_word(client_ext, "EGL_MESA_platform_surfaceless")) {
    dpy = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  }
  if (dpy == EGL_NO_DISPLAY) dpy = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  if (dpy == EGL_NO_DISPLAY) {
    *reason = "no EGL display (neither EGL_MESA_platform_surfaceless nor EGL_DEFAULT_DISPLAY)";
    return false;
  }
  EGLint major = 0, minor = 0;
  if (!eglInitialize(dpy, &major, &minor)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "eglInitialize failed (EGL error 0x%04x)", static_cast<unsigned>(eglGetError()));
    *reason = buf;
    return false;
  }
  display_ = dpy;
  const char* dpy_ext = eglQueryString(dpy, EGL_EXTENSIONS);
  if (!has_word(dpy_ext, "EGL_KHR_surfaceless_context")) {
    *reason = "EGL display lacks EGL_KHR_surfaceless_context";
    return false;
  }
  if (!eglBindAPI(EGL_OPENGL_API)) {
    *reason = "eglBindAPI(EGL_OPENGL_API) failed: the EGL has no desktop OpenGL";
    return false;
  }
  EGLConfig config = nullptr;
  EGLint n = 0;
  const EGLint attrs_pbuffer[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_NONE};
  const EGLint attrs_any[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, EGL_DONT_CARE, EGL_NONE};
  if (!eglChooseConfig(dpy, attrs_pbuffer, &config, 1, &n) || n < 1) {
    n = 0;
    if (!eglChooseConfig(dpy, attrs_any, &config, 1, &n) || n < 1) config = nullptr;
  }
  if (config == nullptr && !has_word(dpy_ext, "EGL_KHR_no_config_context")) {
    *reason = "no EGL config with EGL_OPENGL_BIT";
    return false;
  }
  const EGLint ctx_attrs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                              EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
  EGLContext ctx = eglCreateContext(dpy, config, EGL_NO_CONTEXT, ctx_attrs);
  if (ctx == EGL_NO_CONTEXT) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "no OpenGL 3.3 core context (EGL error 0x%04x)", static_cast<unsigned>(eglGetError()));
    *reason = buf;
    return false;
  }
  context_ = ctx;
  if (!eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
    *reason = "eglMakeCurrent (surfaceless) failed";
    return false;
  }
  const char* r = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const char* v = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  renderer_ = r != nullptr ? r : "";
  version_ = v != nullptr ? v : "";
  if (renderer_.find("llvmpipe") == std::string::npos) {
    *reason = "GL_RENDERER is \"" + renderer_ + "\", not llvmpipe";
    return false;
  }

  std::string log;
  const GLuint vs = compile(GL_VERTEX_SHADER, kVertexShader, &log);
  if (vs == 0) {
    *reason = "vertex shader: " + log;
    return false;
  }
  const GLuint fs = compile(GL_FRAGMENT_SHADER, kFragmentShader, &log);
  if (fs == 0) {
    glDeleteShader(vs);
    *reason = "fragment shader: " + log;
    return false;
  }
  program_ = glCreateProgram();
  glAttachShader(program_, vs);
  glAttachShader(program_, fs);
  glLinkProgram(program_);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(program_, GL_LINK_STATUS, &ok);
  if (!ok) {
    char buf[2048] = {};
    glGetProgramInfoLog(program_, sizeof buf - 1, nullptr, buf);
    *reason = std::string("program link: ") + buf;
    return false;
  }
  loc_mvp_ = glGetUniformLocation(program_, "u_mvp");
  loc_normal_ = glGetUniformLocation(program_, "u_normal_matrix");
  loc_light_ = glGetUniformLocation(program_, "u_light_dir");
  loc_base_ = glGetUniformLocation(program_, "u_base");
  loc_textured_ = glGetUniformLocation(program_, "u_textured");
  loc_lit_ = glGetUniformLocation(program_, "u_lit");
  loc_tex_ = glGetUniformLocation(program_, "u_tex");
  loc_light_scale_ = glGetUniformLocation(program_, "u_light_scale");
  loc_ambient_ = glGetUniformLocation(program_, "u_ambient");

  glGenFramebuffers(1, &fbo_);
  glGenRenderbuffers(1, &color_rb_);
  glGenRenderbuffers(1, &depth_rb_);

  // Fixed state: SCENES.md's depth test (closer wins, ties keep) and culling (CCW front).
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glFrontFace(GL_CCW);
  glDisable(GL_BLEND);
  glDisable(GL_DITHER);
  glClearColor(25.0f / 255.0f, 25.0f / 255.0f, 25.0f / 255.0f, 1.0f);
  glClearDepth(1.0);
  if (glGetError() != GL_NO_ERROR) {
    *reason = "GL error during setup";
    return false;
  }
  return true;
}

GlPeer::~GlPeer() {
  if (display_ == nullptr) return;
  if (context_ != nullptr) {
    if (eglGetCurrentContext() == context_) {
      for (auto& [key, m] : models_) {
        glDeleteVertexArrays(1, &m.vao);
        glDeleteBuffers(1, &m.vbo);
        glDeleteBuffers(1, &m.ibo);
      }
      for (auto& [key, t] : textures_) glDeleteTextures(1, &t);
      if (fbo_) glDeleteFramebuffers(1, &fbo_);
      if (color_rb_) glDeleteRenderbuffers(1, &color_rb_);
      if (depth_rb_) glDeleteRenderbuffers(1, &depth_rb_);
      if (program_) glDeleteProgram(program_);
    }
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
  }
  eglTerminate(display_);
}

void GlPeer::resize(int width, int height) {
  if (width == width_ && height == height_) return;
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glBindRenderbuffer(GL_RENDERBUFFER, color_rb_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
  glBindRenderbuffer(GL_RENDERBUFFER, depth_rb_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color_rb_);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_rb_);
  glViewport(0, 0, width, height);
  width_ = width;
  height_ = height;
}

unsigned GlPeer::texture_for(const Texture* t) {
  auto it = textures_.find(t);
  if (it != textures_.end()) return it->second;
  // GL's texture origin (t = 0) is the first row uploaded; SCENES.md's v = 0 is the image's bottom
  // row, so the rows go up bottom first.
  std::vector<uint32_t> flipped(t->texels.size());
  for (int y = 0; y < t->height; ++y) {
    std::memcpy(flipped.data() + static_cast<std::size_t>(y) * t->width,
                t->texels.data() + static_cast<std::size_t>(t->height - 1 - y) * t->width,
                sizeof(uint32_t) * t->width);
  }
  GLuint tex = 0;
  glGenTextures(1, &tex);
  glBindTexture(GL_TEXTURE_2D, tex);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, t->width, t->height, 0, GL_RGBA, GL_UNSIGNED_BYTE, flipped.data());
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, 0);
  textures_.emplace(t, tex);
  return tex;
}

const GlPeer::GpuModel& GlPeer::upload(const Model& m) {
  auto it = models_.find(&m);
  if (it != models_.end()) return it->second;
  const Mesh& mesh = m.mesh;
  const std::size_t nv = mesh.vertex_count();
  std::vector<float> interleaved(nv * 8);
  for (std::size_t v = 0; v < nv; ++v) {
    float* o = interleaved.data() + v * 8;
    const glm::vec3 p = mesh.positions[v];
    const glm::vec3 n = v < mesh.normals.size() ? mesh.normals[v] : glm::vec3(0.0f, 1.0f, 0.0f);
    const glm::vec2 uv = v < mesh.uvs.size() ? mesh.uvs[v] : glm::vec2(0.0f);
    o[0] = p.x, o[1] = p.y, o[2] = p.z, o[3] = n.x, o[4] = n.y, o[5] = n.z, o[6] = uv.x, o[7] = uv.y;
  }
  GpuModel g;
  glGenVertexArrays(1, &g.vao);
  glBindVertexArray(g.vao);
  glGenBuffers(1, &g.vbo);
  glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(interleaved.size() * sizeof(float)), interleaved.data(),
               GL_STATIC_DRAW);
  glGenBuffers(1, &g.ibo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ibo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(mesh.indices.size() * sizeof(uint32_t)),
               mesh.indices.data(), GL_STATIC_DRAW);
  const GLsizei stride = 8 * sizeof(float);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(0));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(3 * sizeof(float)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(6 * sizeof(float)));
  glBindVertexArray(0);

  // Runs of consecutive triangles with one material, in the mesh's order (draw order matters for
  // depth ties and for quads-64's back-to-front layers).
  const std::size_t tris = mesh.triangle_count();
  for (std::size_t t = 0; t < tris; ++t) {
    const uint16_t mat = t < mesh.triangle_material.size() ? mesh.triangle_material[t] : 0;
    if (!g.draws.empty() && g.draws.back().material == mat) {
      g.draws.back().count += 3;
    } else {
      g.draws.push_back({t * 3, 3, mat});
    }
  }
  for (const Material& mat : m.materials) {
    if (mat.texture && mat.texture->width > 0 && mat.texture->height > 0) texture_for(mat.texture.get());
  }
  return models_.emplace(&m, std::move(g)).first->second;
}

void GlPeer::prepare(const Scene& scene, int width, int height) {
  resize(width, height);
  for (const ModelInstance& inst : scene.instances) {
    if (inst.model == nullptr) continue;
    upload(*inst.model);
    if (inst.material_override && inst.material_override->texture) texture_for(inst.material_override->texture.get());
  }
}

void GlPeer::render(const Scene& scene, ShadingMode shading, int width, int height) {
  prepare(scene, width, height);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  const float cr = static_cast<float>(red_of(scene.clear_color)) / 255.0f;
  const float cg = static_cast<float>(green_of(scene.clear_color)) / 255.0f;
  const float cb = static_cast<float>(blue_of(scene.clear_color)) / 255.0f;
  glClearColor(cr, cg, cb, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glUseProgram(program_);
  glUniform1i(loc_tex_, 0);
  glActiveTexture(GL_TEXTURE0);

  // One directional light plus ambient (the canonical scenes' lighting).
  glm::vec3 ambient = scene.lights.ambient, dir(1.0f), scale(0.0f);
  if (!scene.lights.directional.empty()) {
    const DirectionalLight& l = scene.lights.directional.front();
    dir = glm::normalize(l.direction);
    scale = l.color * l.intensity;
  }
  glUniform3fv(loc_light_, 1, glm::value_ptr(dir));
  glUniform3fv(loc_light_scale_, 1, glm::value_ptr(scale));
  glUniform3fv(loc_ambient_, 1, glm::value_ptr(ambient));
  glUniform1i(loc_lit_, shading == ShadingMode::Unlit ? 0 : 1);

  const glm::mat4& vp = scene.camera.view_projection();
  for (const ModelInstance& inst : scene.instances) {
    if (inst.model == nullptr) continue;
    const GpuModel& g = models_.at(inst.model);
    const glm::mat4 model = inst.transform.matrix();
    const glm::mat4 mvp = vp * model;  // as tilerast's vertex stage: mvp * position
    const glm::mat3 nm = glm::inverseTranspose(glm::mat3(model));
    glUniformMatrix4fv(loc_mvp_, 1, GL_FALSE, glm::value_ptr(mvp));
    glUniformMatrix3fv(loc_normal_, 1, GL_FALSE, glm::value_ptr(nm));
    glBindVertexArray(g.vao);
    for (const Draw& d : g.draws) {
      const Material& mat = inst.material_override ? *inst.material_override
                                                   : inst.model->materials[std::min<std::size_t>(
                                                         d.material, inst.model->materials.size() - 1)];
      const bool textured = mat.texture && mat.texture->width > 0 && mat.texture->height > 0;
      glUniform1i(loc_textured_, textured ? 1 : 0);
      glUniform3fv(loc_base_, 1, glm::value_ptr(mat.diffuse));
      if (textured) glBindTexture(GL_TEXTURE_2D, textures_.at(mat.texture.get()));
      glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(d.count), GL_UNSIGNED_INT,
                     reinterpret_cast<void*>(d.first * sizeof(uint32_t)));
    }
  }
  glBindVertexArray(0);
  glFinish();
}

std::vector<uint32_t> GlPeer::read_pixels() const {
  std::vector<uint32_t> gl(static_cast<std::size_t>(width_) * height_), out(gl.size());
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, gl.data());
  // GL's row 0 is the bottom; ours is the top.
  for (int y = 0; y < height_; ++y) {
    std::memcpy(out.data() + static_cast<std::size_t>(y) * width_,
                gl.data() + static_cast<std::size_t>(height_ - 1 - y) * width_, sizeof(uint32_t) * width_);
  }
  return out;
}

ImageDiff compare_images(const uint32_t* a, int a_stride, const uint32_t* b, int b_stride, int width, int height,
                         int threshold) {
  ImageDiff d;
  double sq = 0.0;
  for (int y = 0; y < height; ++y) {
    const uint32_t* ra = a + static_cast<std::size_t>(y) * a_stride;
    const uint32_t* rb = b + static_cast<std::size_t>(y) * b_stride;
    for (int x = 0; x < width; ++x) {
      int worst = 0;
      for (int c = 0; c < 3; ++c) {
        const int va = static_cast<int>((ra[x] >> (8 * c)) & 0xff), vb = static_cast<int>((rb[x] >> (8 * c)) & 0xff);
        const int diff = std::abs(va - vb);
        sq += static_cast<double>(diff) * diff;
        worst = std::max(worst, diff);
      }
      d.max_diff = std::max(d.max_diff, worst);
      if (worst > threshold) ++d.pixels_over;
    }
  }
  const double n = static_cast<double>(width) * height;
  const double mse = n > 0 ? sq / (3.0 * n) : 0.0;
  d.psnr_db = mse == 0.0 ? std::numeric_limits<double>::infinity() : 10.0 * std::log10(255.0 * 255.0 / mse);
  d.share_over = n > 0 ? static_cast<double>(d.pixels_over) / n : 0.0;
  return d;
}

}  // namespace tr::peer
