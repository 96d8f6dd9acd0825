#include "render/renderer.hpp"

#define GL_GLEXT_PROTOTYPES
#include <GL/glcorearb.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <map>
#include <stdexcept>

#include "render/gl_context.hpp"
#include "render/prediction.hpp"
#include "render/projection.hpp"

namespace flowput::render {

namespace {

// One vertex of everything drawn: table-frame position, texture coordinate, colour.
struct Vertex {
  float x, y, z;
  float u, v;
  Rgba8 c;
};

// The scene program: table-frame positions through the projector, colour × optional texture.
const char* kDrawVs = R"(#version 330 core
layout(location = 0) in vec3 pos;
layout(location = 1) in vec2 uv;
layout(location = 2) in vec4 colour;
uniform mat4 mvp;
out vec2 v_uv;
out vec4 v_colour;
void main() {
  v_uv = uv;
  v_colour = colour;
  gl_Position = mvp * vec4(pos, 1.0);
})";
const char* kDrawFs = R"(#version 330 core
in vec2 v_uv;
in vec4 v_colour;
uniform sampler2D tex;
uniform bool use_tex;
out vec4 frag;
void main() {
  frag = use_tex ? v_colour * texture(tex, v_uv) : v_colour;
})";
// The distortion remap: each projector pixel fetches where its ray fell in the pinhole image.
const char* kRemapVs = R"(#version 330 core
void main() {
  vec2 p = vec2((gl_VertexID == 1) ? 3.0 : -1.0, (gl_VertexID == 2) ? 3.0 : -1.0);
  gl_Position = vec4(p, 0.0, 1.0);
})";
const char* kRemapFs = R"(#version 330 core
uniform sampler2D scene;
uniform sampler2D map;
uniform vec2 scene_size;
out vec4 frag;
void main() {
  vec2 p = texelFetch(map, ivec2(gl_FragCoord.xy), 0).xy;
  vec2 t = (p + 0.5) / scene_size;
  frag = (any(lessThan(t, vec2(0.0))) || any(greaterThan(t, vec2(1.0)))) ? vec4(0.0) : texture(scene, t);
})";

GLuint compile(GLenum type, const char* src) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw std::logic_error(std::string("render: shader does not compile: ") + log);
  }
  return s;
}

GLuint link(const char* vs, const char* fs) {
  const GLuint p = glCreateProgram();
  const GLuint a = compile(GL_VERTEX_SHADER, vs), b = compile(GL_FRAGMENT_SHADER, fs);
  glAttachShader(p, a);
  glAttachShader(p, b);
  glLinkProgram(p);
  glDeleteShader(a);
  glDeleteShader(b);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetProgramInfoLog(p, sizeof log, nullptr, log);
    throw std::logic_error(std::string("render: program does not link: ") + log);
  }
  return p;
}

// Colour texture + depth/stencil renderbuffer.
struct Framebuffer {
  GLuint fbo = 0, colour = 0, depth_stencil = 0;
  int width = 0, height = 0;
};

std::string make_framebuffer(Framebuffer& f, int w, int h, bool depth_stencil) {
  f.width = w, f.height = h;
  glGenFramebuffers(1, &f.fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, f.fbo);
  glGenTextures(1, &f.colour);
  glBindTexture(GL_TEXTURE_2D, f.colour);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, f.colour, 0);
  if (depth_stencil) {
    glGenRenderbuffers(1, &f.depth_stencil);
    glBindRenderbuffer(GL_RENDERBUFFER, f.depth_stencil);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH24_STENCIL8, w, h);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER, f.depth_stencil);
  }
  const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  if (status != GL_FRAMEBUFFER_COMPLETE)
    return "a " + std::to_string(w) + "x" + std::to_string(h) + " framebuffer is incomplete (status 0x" + std::to_string(status) + ")";
  return {};
}

void free_framebuffer(Framebuffer& f) {
  if (f.depth_stencil) glDeleteRenderbuffers(1, &f.depth_stencil);
  if (f.colour) glDeleteTextures(1, &f.colour);
  if (f.fbo) glDeleteFramebuffers(1, &f.fbo);
  f = {};
}

// The corners of a quad, counter-clockwise from its first row's left end, with their texture
// coordinates (first row = the +y' edge).
std::array<Vertex, 4> quad_corners(const RenderQuad& q) {
  const Eigen::Rotation2Df R(q.angle);
  const Eigen::Vector2f hx = R * Eigen::Vector2f(q.size_m.x() / 2, 0), hy = R * Eigen::Vector2f(0, q.size_m.y() / 2);
  auto v = [&](const Eigen::Vector2f& p, float u, float t) { return Vertex{p.x(), p.y(), 0.0f, u, t, q.colour}; };
  return {v(q.centre - hx + hy, 0, 0), v(q.centre - hx - hy, 0, 1), v(q.centre + hx - hy, 1, 1), v(q.centre + hx + hy, 1, 0)};
}

}  // namespace

struct Renderer::Gl {
  std::unique_ptr<GlContext> context;
  CameraModel pinhole;       // what the scene pass draws through
  bool distorted = false;
  Framebuffer scene, out;    // out: only with distortion
  GLuint map_texture = 0;
  GLuint draw_program = 0, remap_program = 0;
  GLint u_mvp = -1, u_tex = -1, u_use_tex = -1, u_scene = -1, u_map = -1, u_scene_size = -1;
  GLuint vao = 0, vbo = 0, empty_vao = 0;
  size_t vbo_capacity = 0;
  struct Texture {
    ImagePtr image;  // kept alive, so its address is not reused while cached
    GLuint id = 0;
    bool used = false;
  };
  std::map<const RgbaImage*, Texture> textures;

  const Framebuffer& final_fb() const { return distorted ? out : scene; }

  GLuint texture(const ImagePtr& img) {
    if (!img || img->empty()) return 0;
    auto it = textures.find(img.get());
    if (it == textures.end()) {
      Texture t;
      t.image = img;
      glGenTextures(1, &t.id);
      glBindTexture(GL_TEXTURE_2D, t.id);
      glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, img->width, img->height, 0, GL_RGBA, GL_UNSIGNED_BYTE, img->data.data());
      glGenerateMipmap(GL_TEXTURE_2D);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
      it = textures.emplace(img.get(), t).first;
    }
    it->second.used = true;
    return it->second.id;
  }

  ~Gl() {
    if (!context) return;
    context->make_current();
    for (auto& [p, t] : textures) glDeleteTextures(1, &t.id);
    free_framebuffer(scene);
    free_framebuffer(out);
    if (map_texture) glDeleteTextures(1, &map_texture);
    if (vbo) glDeleteBuffers(1, &vbo);
    if (vao) glDeleteVertexArrays(1, &vao);
    if (empty_vao) glDeleteVertexArrays(1, &empty_vao);
    if (draw_program) glDeleteProgram(draw_program);
    if (remap_program) glDeleteProgram(remap_program);
  }
};

Renderer::Renderer(const CameraModel& projector, const Pose& T_table_projector, RendererConfig cfg)
    : projector_(projector), T_table_projector_(T_table_projector), cfg_(std::move(cfg)), gl_(std::make_unique<Gl>()) {}

Renderer::~Renderer() = default;

Renderer::Created Renderer::create(const CameraModel& projector, const Pose& T_table_projector, RendererConfig cfg) {
  projector.validate("Renderer::create: projector");
  if (!(cfg.near_m > 0 && cfg.far_m > cfg.near_m)) throw std::invalid_argument("Renderer::create: need 0 < near_m < far_m");
  if (!(cfg.distortion_supersample >= 1)) throw std::invalid_argument("Renderer::create: distortion_supersample must be >= 1");
  Created c;
  ContextResult ctx;
  if (cfg.backend == "egl") ctx = create_egl_context(false, 0);
  else if (cfg.backend == "egl_device") ctx = create_egl_context(true, cfg.egl_device);
  else if (cfg.backend == "window") ctx = create_window_context(cfg.monitor);
  else {
    c.error = "unknown render backend '" + cfg.backend + "' (known: egl, egl_device, window)";
    return c;
  }
  if (!ctx.context) {
    c.error = "render backend '" + cfg.backend + "': " + ctx.error;
    return c;
  }
  std::unique_ptr<Renderer> r(new Renderer(projector, T_table_projector, cfg));
  Gl& g = *r->gl_;
  g.context = std::move(ctx.context);
  if (cfg.backend == "window" && (g.context->screen_width() != projector.width || g.context->screen_height() != projector.height))
    // Scaling would change every pixel's ray: the calibration is for the projector's own resolution.
    c.error = "the window is " + std::to_string(g.context->screen_width()) + "x" + std::to_string(g.context->screen_height()) +
              " but the projector model is " + std::to_string(projector.width) + "x" + std::to_string(projector.height) +
              ": set the monitor's mode to the projector's resolution or calibrate at this one";
  if (!c.error.empty()) return c;

  g.distorted = !projector.distortion.is_zero();
  g.pinhole = g.distorted ? undistorted_view(projector, cfg.distortion_supersample) : projector;
  GLint max_size = 0;
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_size);
  if (g.pinhole.width > max_size || g.pinhole.height > max_size) {
    c.error = "the projector needs a " + std::to_string(g.pinhole.width) + "x" + std::to_string(g.pinhole.height) +
              " frame, more than this GL's limit of " + std::to_string(max_size);
    return c;
  }
  std::string err = make_framebuffer(g.scene, g.pinhole.width, g.pinhole.height, true);
  if (err.empty() && g.distorted) err = make_framebuffer(g.out, projector.width, projector.height, false);
  if (!err.empty()) {
    c.error = err;
    return c;
  }
  g.draw_program = link(kDrawVs, kDrawFs);
  g.u_mvp = glGetUniformLocation(g.draw_program, "mvp");
  g.u_tex = glGetUniformLocation(g.draw_program, "tex");
  g.u_use_tex = glGetUniformLocation(g.draw_program, "use_tex");
  glGenVertexArrays(1, &g.vao);
  glGenBuffers(1, &g.vbo);
  glBindVertexArray(g.vao);
  glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex), reinterpret_cast<void*>(offsetof(Vertex, x)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, sizeof(Vertex), reinterpret_cast<void*>(offsetof(Vertex, u)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 4, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(Vertex), reinterpret_cast<void*>(offsetof(Vertex, c)));
  glBindVertexArray(0);
  if (g.distorted) {
    g.remap_program = link(kRemapVs, kRemapFs);
    g.u_scene = glGetUniformLocation(g.remap_program, "scene");
    g.u_map = glGetUniformLocation(g.remap_program, "map");
    g.u_scene_size = glGetUniformLocation(g.remap_program, "scene_size");
    glGenVertexArrays(1, &g.empty_vao);
    const std::vector<float> map = distortion_map(projector, g.pinhole);
    glGenTextures(1, &g.map_texture);
    glBindTexture(GL_TEXTURE_2D, g.map_texture);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RG32F, projector.width, projector.height, 0, GL_RG, GL_FLOAT, map.data());
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  }
  if (const GLenum e = glGetError(); e != GL_NO_ERROR) {
    c.error = "OpenGL error 0x" + std::to_string(e) + " while setting up the renderer";
    return c;
  }
  c.renderer = std::move(r);
  return c;
}

std::string Renderer::description() const { return gl_->context->description(); }

Pose Renderer::drawn_pose(const RenderObject& o) const {
  return cfg_.predict ? predict_pose(o.T_table_object, o.velocity, o.yaw_rate, cfg_.latency_s) : o.T_table_object;
}

void Renderer::render(const RenderScene& scene) {
  Gl& g = *gl_;
  g.context->make_current();

  // Everything as table-frame triangles in one buffer; draws are ranges of it.
  enum class Kind { object, table, stencil, layer, dot };
  struct Draw {
    Kind kind;
    GLenum mode;
    GLint first;
    GLsizei count;
    GLuint texture;
  };
  std::vector<Vertex> verts;
  std::vector<Draw> draws;
  auto begin = [&] { return static_cast<GLint>(verts.size()); };
  auto end = [&](Kind k, GLenum mode, GLint first, GLuint tex) {
    if (static_cast<GLint>(verts.size()) > first) draws.push_back({k, mode, first, static_cast<GLsizei>(verts.size()) - first, tex});
  };
  auto add_quad = [&](const std::array<Vertex, 4>& q) {
    for (int i : {0, 1, 2, 0, 2, 3}) verts.push_back(q[static_cast<size_t>(i)]);
  };
  auto add_line = [&](const RenderLine& l) {
    Eigen::Vector3f d = l.b - l.a;
    if (d.norm() < 1e-6f) return;
    Eigen::Vector3f side = d.cross(Eigen::Vector3f::UnitZ());
    if (side.norm() < 1e-6f * d.norm()) side = d.cross(Eigen::Vector3f::UnitX());
    side = side.normalized() * (l.width_m / 2);
    auto v = [&](const Eigen::Vector3f& p) { return Vertex{p.x(), p.y(), p.z(), 0, 0, l.colour}; };
    add_quad({v(l.a - side), v(l.a + side), v(l.b + side), v(l.b - side)});
  };

  for (const RenderObject& o : scene.objects) {
    if (!o.mesh) throw std::invalid_argument("Renderer::render: an object without a mesh");
    const TriangleMesh& m = *o.mesh;
    const std::vector<Eigen::Vector2f>& uv = m.uv.size() == m.vertices.size() ? m.uv : o.uv;
    const bool textured = o.texture && uv.size() == m.vertices.size();
    const bool per_triangle = o.triangle_colours.size() == m.triangles.size();
    const Pose T = drawn_pose(o);
    const GLint first = begin();
    for (size_t t = 0; t < m.triangles.size(); ++t) {
      Rgba8 c = per_triangle && !textured ? o.triangle_colours[t] : o.colour;
      for (int k = 0; k < 3; ++k) {
        const int i = m.triangles[t][k];
        const Eigen::Vector3f p = T * m.vertices[static_cast<size_t>(i)];
        const Eigen::Vector2f st = textured ? uv[static_cast<size_t>(i)] : Eigen::Vector2f::Zero();
        verts.push_back({p.x(), p.y(), p.z(), st.x(), st.y(), c});
      }
    }
    end(Kind::object, GL_TRIANGLES, first, textured ? g.texture(o.texture) : 0);
  }
  for (const RenderLayer& l : scene.layers) {
    if (l.clip.size() >= 3) {
      const GLint first = begin();
      for (const auto& p : l.clip) verts.push_back({p.x(), p.y(), 0.0f, 0, 0, {}});
      end(Kind::stencil, GL_TRIANGLE_FAN, first, 0);
    }
    const GLint first = begin();
    add_quad(quad_corners(l.placement));
    end(Kind::layer, GL_TRIANGLES, first, g.texture(l.placement.image));
  }
  {
    const GLint first = begin();
    for (const RenderLine& l : scene.lines) add_line(l);
    end(Kind::table, GL_TRIANGLES, first, 0);
  }
  for (const RenderQuad& q : scene.quads) {
    if (q.leader) {
      const GLint first = begin();
      add_line(*q.leader);
      end(Kind::table, GL_TRIANGLES, first, 0);
    }
    const GLint first = begin();
    add_quad(quad_corners(q));
    end(Kind::table, GL_TRIANGLES, first, g.texture(q.image));
  }
  const Eigen::Vector3f centre = T_table_projector_.translation();
  for (const RenderDot& d : scene.dots) {
    // A disc facing the projector: round in the projector's image, so round wherever it lands.
    const Eigen::Vector3f view = (d.p_table - centre).normalized();
    Eigen::Vector3f a = view.cross(Eigen::Vector3f::UnitX());
    if (a.norm() < 0.1f) a = view.cross(Eigen::Vector3f::UnitY());
    a.normalize();
    const Eigen::Vector3f b = view.cross(a);
    const GLint first = begin();
    constexpr int kSegments = 32;
    verts.push_back({d.p_table.x(), d.p_table.y(), d.p_table.z(), 0, 0, d.colour});
    for (int k = 0; k <= kSegments; ++k) {
      const float phi = 2 * static_cast<float>(M_PI) * k / kSegments;
      const Eigen::Vector3f p = d.p_table + d.radius_m * (std::cos(phi) * a + std::sin(phi) * b);
      verts.push_back({p.x(), p.y(), p.z(), 0, 0, d.colour});
    }
    end(Kind::dot, GL_TRIANGLE_FAN, first, 0);
  }

  // The scene pass, through the pinhole.
  glBindFramebuffer(GL_FRAMEBUFFER, g.scene.fbo);
  glViewport(0, 0, g.scene.width, g.scene.height);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glDepthMask(GL_TRUE);
  glStencilMask(0xff);
  glClearColor(0, 0, 0, 1);
  glClearDepth(1);
  glClearStencil(0);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);
  glDisable(GL_CULL_FACE);
  glEnable(GL_BLEND);
  glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  glUseProgram(g.draw_program);
  const Eigen::Matrix4f mvp = gl_projection(g.pinhole, cfg_.near_m, cfg_.far_m) * T_table_projector_.inverse().matrix();
  glUniformMatrix4fv(g.u_mvp, 1, GL_FALSE, mvp.data());
  glUniform1i(g.u_tex, 0);
  glActiveTexture(GL_TEXTURE0);
  glBindVertexArray(g.vao);
  glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
  const size_t bytes = verts.size() * sizeof(Vertex);
  if (bytes > g.vbo_capacity) {
    g.vbo_capacity = std::max(bytes, 2 * g.vbo_capacity);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(g.vbo_capacity), nullptr, GL_STREAM_DRAW);
  }
  if (bytes > 0) glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(bytes), verts.data());
  bool stencil_set = false;
  for (const Draw& d : draws) {
    // Objects write depth; what lies on the table is tested against them but not against each
    // other (painter's order: same plane, no z-fighting); dots are on top of everything.
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LEQUAL);
    glDepthMask(d.kind == Kind::object ? GL_TRUE : GL_FALSE);
    if (d.kind == Kind::dot) glDisable(GL_DEPTH_TEST);
    if (d.kind == Kind::stencil) {
      // Even-odd fill of the contour into stencil bit 0: every pixel a fan triangle covers flips.
      glEnable(GL_STENCIL_TEST);
      glDisable(GL_DEPTH_TEST);
      glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
      glStencilMask(1);
      glStencilFunc(GL_ALWAYS, 0, 1);
      glStencilOp(GL_KEEP, GL_KEEP, GL_INVERT);
      stencil_set = true;
    } else if (d.kind == Kind::layer && stencil_set) {
      glEnable(GL_STENCIL_TEST);
      glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
      glStencilFunc(GL_EQUAL, 1, 1);
      glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
    } else {
      glDisable(GL_STENCIL_TEST);
      glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    }
    glUniform1i(g.u_use_tex, d.texture != 0);
    glBindTexture(GL_TEXTURE_2D, d.texture);
    glDrawArrays(d.mode, d.first, d.count);
    if (d.kind == Kind::layer && stencil_set) {
      glStencilMask(0xff);
      glClear(GL_STENCIL_BUFFER_BIT);
      stencil_set = false;
    }
  }
  glDisable(GL_STENCIL_TEST);
  glDepthMask(GL_TRUE);

  // The distortion pass.
  if (g.distorted) {
    glBindFramebuffer(GL_FRAMEBUFFER, g.out.fbo);
    glViewport(0, 0, g.out.width, g.out.height);
    glDisable(GL_DEPTH_TEST);
    glDisable(GL_BLEND);
    glUseProgram(g.remap_program);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, g.scene.colour);
    glActiveTexture(GL_TEXTURE1);
    glBindTexture(GL_TEXTURE_2D, g.map_texture);
    glUniform1i(g.u_scene, 0);
    glUniform1i(g.u_map, 1);
    glUniform2f(g.u_scene_size, static_cast<float>(g.scene.width), static_cast<float>(g.scene.height));
    glBindVertexArray(g.empty_vao);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glActiveTexture(GL_TEXTURE0);
  }
  glBindVertexArray(0);
  g.context->present(g.final_fb().fbo, projector_.width, projector_.height);

  // Images no scene refers to any more leave the GPU.
  for (auto it = g.textures.begin(); it != g.textures.end();) {
    if (!it->second.used) {
      glDeleteTextures(1, &it->second.id);
      it = g.textures.erase(it);
    } else {
      it->second.used = false;
      ++it;
    }
  }
  if (const GLenum e = glGetError(); e != GL_NO_ERROR) throw std::runtime_error("Renderer::render: OpenGL error " + std::to_string(e));
}

RgbaImage Renderer::read_rgba() const {
  gl_->context->make_current();
  const Framebuffer& f = gl_->final_fb();
  RgbaImage img(f.width, f.height);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, f.fbo);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, f.width, f.height, GL_RGBA, GL_UNSIGNED_BYTE, img.data.data());
  return img;
}

ColorImage Renderer::read_rgb() const { return to_rgb(read_rgba()); }

RgbaImage to_rgba(const ColorImage& rgb) {
  RgbaImage out(rgb.width, rgb.height);
  for (size_t i = 0; i < rgb.data.size(); ++i) out.data[i] = {rgb.data[i].r, rgb.data[i].g, rgb.data[i].b, 255};
  return out;
}

ColorImage to_rgb(const RgbaImage& rgba) {
  ColorImage out(rgba.width, rgba.height);
  for (size_t i = 0; i < rgba.data.size(); ++i) out.data[i] = {rgba.data[i].r, rgba.data[i].g, rgba.data[i].b};
  return out;
}

}  // namespace flowput::render
