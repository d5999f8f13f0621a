#include "render/renderer.h"

#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>
#include <GL/glext.h>

#include <algorithm>
#include <cstdlib>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "render/depth_raster.h"

namespace tg::render {
namespace {

// Vertices arrive in the world frame (the renderer batches every instance into one buffer, so
// one draw call renders the whole snapshot: on llvmpipe the cost of a frame was in its draw
// calls, not its triangles).
const char* kVertex = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec3 color;
layout(location = 3) in int object_id;
uniform mat4 view;        // world -> camera frame (x right, y down, z forward)
uniform mat4 projection;  // camera frame -> clip
out vec3 n_c;
out vec3 c_v;
out float z_c;
flat out int id_v;
void main() {
  vec4 p = view * vec4(position, 1.0);
  n_c = mat3(view) * normal;
  c_v = color;
  id_v = object_id;
  z_c = p.z;
  // y stays down: GL's bottom-up rows then read back top row first.
  gl_Position = projection * vec4(p.x, p.y, -p.z, 1.0);
}
)";

const char* kFragment = R"(#version 330 core
in vec3 n_c;
in vec3 c_v;
in float z_c;
flat in int id_v;
layout(location = 0) out vec4 out_color;
layout(location = 1) out float out_depth;
layout(location = 2) out int out_id;
void main() {
  // A headlight: surfaces facing the camera are brightest.
  float lambert = abs(normalize(n_c).z);
  out_color = vec4(c_v * (0.35 + 0.65 * lambert), 1.0);
  out_depth = z_c;
  out_id = id_v;
}
)";

// Depth only: one output per pixel (perception cameras).
const char* kFragmentDepth = R"(#version 330 core
in float z_c;
layout(location = 1) out float out_depth;
void main() { out_depth = z_c; }
)";

GLuint compile(GLenum type, const char* src) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[1024] = {};
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw Error(std::string("renderer: shader does not compile: ") + log);
  }
  return s;
}

}  // namespace

struct Renderer::Impl {
  GlContext& ctx;
  struct Program {
    GLuint id = 0;
    GLint u_view = -1, u_proj = -1;
  } full, depth_only;
  // The batch: static per-vertex colour and id, per-revision world positions and normals.
  GLuint vao = 0, vbo_static = 0, vbo_dynamic = 0, ibo = 0;
  GLsizei index_count = 0, closed_count = 0;  // indices in all, and of the closed meshes (drawn first, back faces culled)
  std::vector<std::size_t> order;             // instances in batch order: closed meshes first
  std::vector<std::uint32_t> indices;         // the batch's triangles (also in the GL buffer)
  std::vector<RasterBatch::Part> parts;       // per instance in batch order: its indices and vertices
  DepthRasterizer raster;
  DepthBackend backend = DepthBackend::Gl;
  std::uint64_t posed_revision = 0;           // of the world vertices in `dynamic`
  std::uint64_t fixed_revision = 0;           // bumped whenever a fixed instance's vertices change
  std::vector<Eigen::Matrix4f> fixed_pose;    // per part: the fixed instance's pose, scale and stretch last posed
  bool cpu_pending = false;                   // draw() left a depth image to the CPU rasterizer
  Intrinsics cpu_K;
  Pose cpu_X_WC = Pose::Identity();
  const Snapshot* layout_of = nullptr;  // the snapshot whose layout (meshes, instances) is loaded
  std::size_t layout_meshes = 0, layout_instances = 0;
  std::uint64_t uploaded_revision = 0;
  std::vector<float> dynamic;  // x y z nx ny nz per vertex, world frame
  GLuint fbo = 0, tex_color = 0, tex_depth = 0, tex_id = 0, rb_depth = 0;
  int fb_w = 0, fb_h = 0;
  int drawn_w = 0, drawn_h = 0;  // the frame draw() left in the framebuffer
  Images drawn_images = Images::All;

  explicit Impl(GlContext& c) : ctx(c) {}

  void free_batch() {
    if (vao) glDeleteVertexArrays(1, &vao);
    GLuint b[] = {vbo_static, vbo_dynamic, ibo};
    glDeleteBuffers(3, b);
    vao = vbo_static = vbo_dynamic = ibo = 0;
    layout_of = nullptr;
  }

  // Index buffer and static attributes for the snapshot's instances (once per layout).
  void load_layout(const Snapshot& s) {
    free_batch();
    std::vector<float> colors;
    std::vector<std::int32_t> ids;
    indices.clear();
    parts.clear();
    std::uint32_t base = 0;
    order.clear();
    for (int pass = 0; pass < 2; ++pass)
      for (std::size_t k = 0; k < s.instances.size(); ++k) {
        const int mesh = s.instances[k].mesh;
        if (mesh < 0 || mesh >= static_cast<int>(s.meshes.size())) throw Error("renderer: instance names no mesh");
        if (s.meshes[static_cast<std::size_t>(mesh)].closed == (pass == 0)) order.push_back(k);
      }
    closed_count = 0;
    for (std::size_t k : order) {
      const Instance& inst = s.instances[k];
      const MeshData& m = s.meshes[static_cast<std::size_t>(inst.mesh)];
      if (!m.stretch_side.empty() && m.stretch_side.size() != m.vertices.size())
        throw Error("renderer: a mesh's stretch_side does not have one entry per vertex");
      for (std::size_t v = 0; v < m.vertices.size(); ++v) {
        colors.insert(colors.end(), {inst.color.x(), inst.color.y(), inst.color.z()});
        ids.push_back(inst.object_id);
      }
      RasterBatch::Part part;
      part.first_index = static_cast<std::uint32_t>(indices.size());
      part.first_vertex = base;
      part.vertex_count = static_cast<std::uint32_t>(m.vertices.size());
      part.closed = m.closed;
      part.fixed = inst.fixed;
      if (m.indices.size() % 3) throw Error("renderer: a mesh's index count is not a multiple of 3");
      for (std::uint32_t k : m.indices) {
        if (k >= m.vertices.size()) throw Error("renderer: a mesh index is out of range");
        indices.push_back(base + k);
      }
      part.index_count = static_cast<std::uint32_t>(indices.size()) - part.first_index;
      parts.push_back(part);
      base += static_cast<std::uint32_t>(m.vertices.size());
      if (m.closed) closed_count = static_cast<GLsizei>(indices.size());
    }
    dynamic.assign(static_cast<std::size_t>(base) * 6, 0.0f);
    glGenVertexArrays(1, &vao);
    glBindVertexArray(vao);
    glGenBuffers(1, &vbo_dynamic);
    glBindBuffer(GL_ARRAY_BUFFER, vbo_dynamic);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(dynamic.size() * sizeof(float)), nullptr, GL_DYNAMIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), reinterpret_cast<void*>(3 * sizeof(float)));
    glGenBuffers(1, &vbo_static);
    glBindBuffer(GL_ARRAY_BUFFER, vbo_static);
    const std::size_t color_bytes = colors.size() * sizeof(float), id_bytes = ids.size() * sizeof(std::int32_t);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(color_bytes + id_bytes), nullptr, GL_STATIC_DRAW);
    glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(color_bytes), colors.data());
    glBufferSubData(GL_ARRAY_BUFFER, static_cast<GLintptr>(color_bytes), static_cast<GLsizeiptr>(id_bytes), ids.data());
    glEnableVertexAttribArray(2);
    glVertexAttribPointer(2, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
    glEnableVertexAttribArray(3);
    glVertexAttribIPointer(3, 1, GL_INT, sizeof(std::int32_t), reinterpret_cast<void*>(color_bytes));
    glGenBuffers(1, &ibo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(indices.size() * sizeof(std::uint32_t)), indices.data(),
                 GL_STATIC_DRAW);
    glBindVertexArray(0);
    index_count = static_cast<GLsizei>(indices.size());
    layout_of = &s;
    layout_meshes = s.meshes.size();
    layout_instances = s.instances.size();
    uploaded_revision = 0;
    posed_revision = 0;
    // Another layout (other meshes, maybe another model): no image of fixed parts carries over.
    fixed_pose.clear();
    ++fixed_revision;
  }

  // World-frame vertices of every instance at its current pose (and scale), then in the GL
  // buffer.
  void upload_poses(const Snapshot& s) {
    pose_vertices(s);
    glBindBuffer(GL_ARRAY_BUFFER, vbo_dynamic);
    glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(dynamic.size() * sizeof(float)), dynamic.data());
    uploaded_revision = s.revision;
  }

  void pose_vertices(const Snapshot& s) {
    if (s.revision != 0 && s.revision == posed_revision) return;
    if (fixed_pose.size() != order.size()) {
      fixed_pose.assign(order.size(), Eigen::Matrix4f::Constant(std::numeric_limits<float>::quiet_NaN()));
      ++fixed_revision;
    }
    for (std::size_t p = 0; p < order.size(); ++p) {
      const Instance& inst = s.instances[order[p]];
      if (!parts[p].fixed) continue;  // as the layout was loaded: what the rasterizer caches
      Eigen::Matrix4f key = inst.X_WM.matrix().cast<float>();
      key.row(3) << inst.scale.x(), inst.scale.y(), inst.scale.z(), inst.stretch;
      if (!(key == fixed_pose[p])) {
        fixed_pose[p] = key;
        ++fixed_revision;
      }
    }
    std::size_t o = 0;
    for (std::size_t k : order) {
      const Instance& inst = s.instances[k];
      const MeshData& m = s.meshes[static_cast<std::size_t>(inst.mesh)];
      const Eigen::Matrix3f R = inst.X_WM.linear().cast<float>();
      const Eigen::Matrix3f RS = R * inst.scale.asDiagonal();
      const Eigen::Vector3f t = inst.X_WM.translation().cast<float>();
      const Eigen::Vector3f half = RS.col(2) * (0.5f * inst.stretch);
      const bool stretched = !m.stretch_side.empty();
      for (std::size_t v = 0; v < m.vertices.size(); ++v) {
        Eigen::Vector3f p = RS * m.vertices[v] + t;
        if (stretched) p += m.stretch_side[v] * half;
        const Eigen::Vector3f n = R * (v < m.normals.size() ? m.normals[v] : Eigen::Vector3f::UnitZ());
        float* d = dynamic.data() + o;
        d[0] = p.x(), d[1] = p.y(), d[2] = p.z(), d[3] = n.x(), d[4] = n.y(), d[5] = n.z();
        o += 6;
      }
    }
    posed_revision = s.revision;
  }

  RasterBatch batch() const {
    RasterBatch b;
    b.positions = dynamic.data();
    b.stride = 6;
    b.indices = indices;
    b.parts = parts;
    b.fixed_revision = fixed_revision;
    return b;
  }

  void free_framebuffer() {
    if (fbo) glDeleteFramebuffers(1, &fbo);
    GLuint tex[] = {tex_color, tex_depth, tex_id};
    glDeleteTextures(3, tex);
    if (rb_depth) glDeleteRenderbuffers(1, &rb_depth);
    fbo = tex_color = tex_depth = tex_id = rb_depth = 0;
  }

  void ensure_framebuffer(int w, int h) {
    if (fbo && w == fb_w && h == fb_h) return;
    free_framebuffer();
    fb_w = w;
    fb_h = h;
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    auto texture = [&](GLuint& t, GLint internal, GLenum format, GLenum type, GLenum attachment) {
      glGenTextures(1, &t);
      glBindTexture(GL_TEXTURE_2D, t);
      glTexImage2D(GL_TEXTURE_2D, 0, internal, w, h, 0, format, type, nullptr);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      glFramebufferTexture2D(GL_FRAMEBUFFER, attachment, GL_TEXTURE_2D, t, 0);
    };
    texture(tex_color, GL_RGBA8, GL_RGBA, GL_UNSIGNED_BYTE, GL_COLOR_ATTACHMENT0);
    texture(tex_depth, GL_R32F, GL_RED, GL_FLOAT, GL_COLOR_ATTACHMENT1);
    texture(tex_id, GL_R32I, GL_RED_INTEGER, GL_INT, GL_COLOR_ATTACHMENT2);
    glGenRenderbuffers(1, &rb_depth);
    glBindRenderbuffer(GL_RENDERBUFFER, rb_depth);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, w, h);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb_depth);
    const GLenum buffers[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
    glDrawBuffers(3, buffers);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw Error("renderer: the offscreen framebuffer is incomplete on " + ctx.renderer());
  }
};

Renderer::Renderer(GlContext& context) : impl_(std::make_unique<Impl>(context)) {
  context.make_current();
  Impl& I = *impl_;
  auto link = [&](Impl::Program& p, const char* fragment) {
    const GLuint vs = compile(GL_VERTEX_SHADER, kVertex), fs = compile(GL_FRAGMENT_SHADER, fragment);
    p.id = glCreateProgram();
    glAttachShader(p.id, vs);
    glAttachShader(p.id, fs);
    glLinkProgram(p.id);
    glDeleteShader(vs);
    glDeleteShader(fs);
    GLint ok = 0;
    glGetProgramiv(p.id, GL_LINK_STATUS, &ok);
    if (!ok) throw Error("renderer: shader program does not link on " + context.renderer());
    p.u_view = glGetUniformLocation(p.id, "view");
    p.u_proj = glGetUniformLocation(p.id, "projection");
  };
  link(I.full, kFragment);
  link(I.depth_only, kFragmentDepth);
  I.backend = default_depth_backend(context.renderer());
}

DepthBackend default_depth_backend(const std::string& gl_renderer) {
  if (const char* env = std::getenv("TWINGUARD_DEPTH_RENDERER"); env && *env) {
    const std::string v = env;
    if (v == "gl") return DepthBackend::Gl;
    if (v == "cpu") return DepthBackend::Cpu;
    if (v != "auto")
      throw Error("TWINGUARD_DEPTH_RENDERER must be auto, gl or cpu, got '" + v + "'");
  }
  for (const char* software : {"llvmpipe", "softpipe", "swrast", "SwiftShader"})
    if (gl_renderer.find(software) != std::string::npos) return DepthBackend::Cpu;
  return DepthBackend::Gl;
}

DepthBackend Renderer::depth_backend() const { return impl_->backend; }
void Renderer::set_depth_backend(DepthBackend b) { impl_->backend = b; }

Renderer::~Renderer() {
  impl_->ctx.make_current();
  impl_->free_batch();
  impl_->free_framebuffer();
  if (impl_->full.id) glDeleteProgram(impl_->full.id);
  if (impl_->depth_only.id) glDeleteProgram(impl_->depth_only.id);
}

void Renderer::upload_meshes(const Snapshot& snapshot) {
  impl_->ctx.make_current();
  impl_->load_layout(snapshot);
}

void Renderer::render(const Snapshot& snapshot, const Intrinsics& K, const Pose& X_WC, Frame& out, Images images) {
  draw(snapshot, K, X_WC, images);
  read(out);
}

void Renderer::draw(const Snapshot& snapshot, const Intrinsics& K, const Pose& X_WC, Images images) {
  Impl& I = *impl_;
  if (K.width <= 0 || K.height <= 0 || !(K.fx > 0 && K.fy > 0) || !(K.near_m > 0 && K.far_m > K.near_m))
    throw Error("renderer: bad intrinsics (positive size and focal lengths, 0 < near < far)");
  I.ctx.make_current();
  if (I.layout_of != &snapshot || I.layout_meshes != snapshot.meshes.size() || I.layout_instances != snapshot.instances.size())
    I.load_layout(snapshot);
  if (images == Images::Depth && I.backend == DepthBackend::Cpu) {
    // Rasterized on the CPU when read.
    I.pose_vertices(snapshot);
    I.cpu_pending = true;
    I.cpu_K = K;
    I.cpu_X_WC = X_WC;
    I.drawn_w = K.width;
    I.drawn_h = K.height;
    I.drawn_images = images;
    return;
  }
  I.cpu_pending = false;
  if (snapshot.revision == 0 || snapshot.revision != I.uploaded_revision) I.upload_poses(snapshot);
  I.ensure_framebuffer(K.width, K.height);
  glBindFramebuffer(GL_FRAMEBUFFER, I.fbo);
  glViewport(0, 0, K.width, K.height);
  glEnable(GL_DEPTH_TEST);
  const bool all = images == Images::All;
  const GLenum buffers_all[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
  const GLenum buffers_depth[] = {GL_NONE, GL_COLOR_ATTACHMENT1, GL_NONE};
  glDrawBuffers(3, all ? buffers_all : buffers_depth);
  const float clear_color[] = {0.0f, 0.0f, 0.0f, 1.0f}, clear_depth[] = {0.0f, 0.0f, 0.0f, 0.0f};
  const GLint clear_id[] = {0, 0, 0, 0};
  if (all) glClearBufferfv(GL_COLOR, 0, clear_color);
  glClearBufferfv(GL_COLOR, 1, clear_depth);
  if (all) glClearBufferiv(GL_COLOR, 2, clear_id);
  glClear(GL_DEPTH_BUFFER_BIT);
  // Pinhole projection, pixel centres at integer (u, v) as in OpenCV: NDC x = 2(u + 0.5)/w - 1
  // with u = fx x/z + cx, and NDC y = 1 - 2(v + 0.5)/h (GL rows run bottom-up).
  const double w = K.width, h = K.height, n = K.near_m, f = K.far_m;
  Eigen::Matrix4f P = Eigen::Matrix4f::Zero();
  P(0, 0) = static_cast<float>(2 * K.fx / w);
  P(0, 2) = static_cast<float>(1 - 2 * (K.cx + 0.5) / w);
  P(1, 1) = static_cast<float>(2 * K.fy / h);
  P(1, 2) = static_cast<float>(1 - 2 * (K.cy + 0.5) / h);
  P(2, 2) = static_cast<float>(-(f + n) / (f - n));
  P(2, 3) = static_cast<float>(-2 * f * n / (f - n));
  P(3, 2) = -1.0f;
  const Impl::Program& prog = all ? I.full : I.depth_only;
  glUseProgram(prog.id);
  glUniformMatrix4fv(prog.u_proj, 1, GL_FALSE, P.data());
  const Eigen::Matrix4f V = X_WC.inverse().matrix().cast<float>();
  glUniformMatrix4fv(prog.u_view, 1, GL_FALSE, V.data());
  glBindVertexArray(I.vao);
  // Closed meshes without their back faces. The projection keeps the camera's y down, which
  // mirrors the image in GL's window coordinates: a face counter-clockwise seen from outside
  // arrives clockwise.
  if (I.closed_count > 0) {
    glEnable(GL_CULL_FACE);
    glFrontFace(GL_CW);
    glCullFace(GL_BACK);
    glDrawElements(GL_TRIANGLES, I.closed_count, GL_UNSIGNED_INT, nullptr);
    glDisable(GL_CULL_FACE);
  }
  if (I.index_count > I.closed_count)
    glDrawElements(GL_TRIANGLES, I.index_count - I.closed_count, GL_UNSIGNED_INT,
                   reinterpret_cast<const void*>(static_cast<std::uintptr_t>(I.closed_count) * sizeof(std::uint32_t)));
  glBindVertexArray(0);
  glFlush();
  I.drawn_w = K.width;
  I.drawn_h = K.height;
  I.drawn_images = images;
}

void Renderer::read(Frame& out) {
  Impl& I = *impl_;
  TG_ASSERT(I.drawn_w > 0, "Renderer::read without draw");
  if (I.cpu_pending) {
    const std::size_t npx = static_cast<std::size_t>(I.cpu_K.width) * static_cast<std::size_t>(I.cpu_K.height);
    out.width = I.cpu_K.width;
    out.height = I.cpu_K.height;
    out.rgb.clear();
    out.ids.clear();
    out.depth.resize(npx);
    I.raster.render(I.batch(), I.cpu_K, I.cpu_X_WC, out.depth.data());
    return;
  }
  I.ctx.make_current();
  glBindFramebuffer(GL_FRAMEBUFFER, I.fbo);
  const Intrinsics K = [&] {
    Intrinsics k;
    k.width = I.drawn_w;
    k.height = I.drawn_h;
    return k;
  }();
  // Read back: rows come out top first (the projection keeps y down).
  const std::size_t npx = static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height);
  out.width = K.width;
  out.height = K.height;
  const bool all = I.drawn_images == Images::All;
  out.rgb.resize(all ? npx * 3 : 0);
  out.depth.resize(npx);
  out.ids.resize(all ? npx : 0);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  if (all) {
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glReadPixels(0, 0, K.width, K.height, GL_RGB, GL_UNSIGNED_BYTE, out.rgb.data());
  }
  glReadBuffer(GL_COLOR_ATTACHMENT1);
  glReadPixels(0, 0, K.width, K.height, GL_RED, GL_FLOAT, out.depth.data());
  if (all) {
    glReadBuffer(GL_COLOR_ATTACHMENT2);
    glReadPixels(0, 0, K.width, K.height, GL_RED_INTEGER, GL_INT, out.ids.data());
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

}  // namespace tg::render
