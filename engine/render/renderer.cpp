#include "render/renderer.h"

#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>
#include <GL/glext.h>

#include <algorithm>
#include <string>
#include <vector>

#include "core/error.h"

namespace tg::render {
namespace {

const char* kVertex = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
uniform mat4 model_view;  // mesh frame -> camera frame (x right, y down, z forward)
uniform mat4 projection;  // camera frame -> clip
out vec3 n_c;
out float z_c;
void main() {
  vec4 p = model_view * vec4(position, 1.0);
  n_c = mat3(model_view) * normal;
  z_c = p.z;
  gl_Position = projection * vec4(p.x, -p.y, -p.z, 1.0);
}
)";

const char* kFragment = R"(#version 330 core
in vec3 n_c;
in float z_c;
uniform vec3 color;
uniform int object_id;
layout(location = 0) out vec4 out_color;
layout(location = 1) out float out_depth;
layout(location = 2) out int out_id;
void main() {
  // A headlight: surfaces facing the camera are brightest.
  float lambert = abs(normalize(n_c).z);
  out_color = vec4(color * (0.35 + 0.65 * lambert), 1.0);
  out_depth = z_c;
  out_id = object_id;
}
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

struct GpuMesh {
  GLuint vao = 0, vbo = 0, ibo = 0;
  GLsizei count = 0;
};

}  // namespace

struct Renderer::Impl {
  GlContext& ctx;
  GLuint program = 0;
  GLint u_mv = -1, u_proj = -1, u_color = -1, u_id = -1;
  std::vector<GpuMesh> meshes;
  const Snapshot* uploaded = nullptr;
  std::size_t uploaded_count = 0;
  GLuint fbo = 0, tex_color = 0, tex_depth = 0, tex_id = 0, rb_depth = 0;
  int fb_w = 0, fb_h = 0;
  std::vector<std::uint8_t> rgba;

  explicit Impl(GlContext& c) : ctx(c) {}

  void free_meshes() {
    for (auto& m : meshes) {
      glDeleteVertexArrays(1, &m.vao);
      glDeleteBuffers(1, &m.vbo);
      glDeleteBuffers(1, &m.ibo);
    }
    meshes.clear();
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
  const GLuint vs = compile(GL_VERTEX_SHADER, kVertex), fs = compile(GL_FRAGMENT_SHADER, kFragment);
  I.program = glCreateProgram();
  glAttachShader(I.program, vs);
  glAttachShader(I.program, fs);
  glLinkProgram(I.program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(I.program, GL_LINK_STATUS, &ok);
  if (!ok) throw Error("renderer: shader program does not link on " + context.renderer());
  I.u_mv = glGetUniformLocation(I.program, "model_view");
  I.u_proj = glGetUniformLocation(I.program, "projection");
  I.u_color = glGetUniformLocation(I.program, "color");
  I.u_id = glGetUniformLocation(I.program, "object_id");
}

Renderer::~Renderer() {
  impl_->ctx.make_current();
  impl_->free_meshes();
  impl_->free_framebuffer();
  if (impl_->program) glDeleteProgram(impl_->program);
}

void Renderer::upload_meshes(const Snapshot& snapshot) {
  Impl& I = *impl_;
  I.ctx.make_current();
  I.free_meshes();
  for (const MeshData& m : snapshot.meshes) {
    GpuMesh g;
    std::vector<float> interleaved;
    interleaved.reserve(m.vertices.size() * 6);
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      interleaved.insert(interleaved.end(), {m.vertices[i].x(), m.vertices[i].y(), m.vertices[i].z()});
      const Eigen::Vector3f n = i < m.normals.size() ? m.normals[i] : Eigen::Vector3f::UnitZ();
      interleaved.insert(interleaved.end(), {n.x(), n.y(), n.z()});
    }
    glGenVertexArrays(1, &g.vao);
    glBindVertexArray(g.vao);
    glGenBuffers(1, &g.vbo);
    glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(interleaved.size() * sizeof(float)), interleaved.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &g.ibo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ibo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(m.indices.size() * sizeof(std::uint32_t)), m.indices.data(),
                 GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), reinterpret_cast<void*>(3 * sizeof(float)));
    g.count = static_cast<GLsizei>(m.indices.size());
    I.meshes.push_back(g);
  }
  glBindVertexArray(0);
  I.uploaded = &snapshot;
  I.uploaded_count = snapshot.meshes.size();
}

void Renderer::render(const Snapshot& snapshot, const Intrinsics& K, const Pose& X_WC, Frame& out) {
  Impl& I = *impl_;
  if (K.width <= 0 || K.height <= 0 || !(K.fx > 0 && K.fy > 0) || !(K.near_m > 0 && K.far_m > K.near_m))
    throw Error("renderer: bad intrinsics (positive size and focal lengths, 0 < near < far)");
  I.ctx.make_current();
  if (I.uploaded != &snapshot || I.uploaded_count != snapshot.meshes.size()) upload_meshes(snapshot);
  I.ensure_framebuffer(K.width, K.height);
  glBindFramebuffer(GL_FRAMEBUFFER, I.fbo);
  glViewport(0, 0, K.width, K.height);
  glEnable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  const float clear_color[] = {0.0f, 0.0f, 0.0f, 1.0f}, clear_depth[] = {0.0f, 0.0f, 0.0f, 0.0f};
  const GLint clear_id[] = {0, 0, 0, 0};
  glClearBufferfv(GL_COLOR, 0, clear_color);
  glClearBufferfv(GL_COLOR, 1, clear_depth);
  glClearBufferiv(GL_COLOR, 2, clear_id);
  glClear(GL_DEPTH_BUFFER_BIT);
  // Pinhole projection, pixel centres at integer (u, v) as in OpenCV: NDC x = 2(u + 0.5)/w - 1
  // with u = fx x/z + cx, and NDC y = 1 - 2(v + 0.5)/h (GL rows run bottom-up).
  const double w = K.width, h = K.height, n = K.near_m, f = K.far_m;
  Eigen::Matrix4f P = Eigen::Matrix4f::Zero();
  P(0, 0) = static_cast<float>(2 * K.fx / w);
  P(0, 2) = static_cast<float>(1 - 2 * (K.cx + 0.5) / w);
  P(1, 1) = static_cast<float>(2 * K.fy / h);
  P(1, 2) = static_cast<float>(2 * (K.cy + 0.5) / h - 1);
  P(2, 2) = static_cast<float>(-(f + n) / (f - n));
  P(2, 3) = static_cast<float>(-2 * f * n / (f - n));
  P(3, 2) = -1.0f;
  glUseProgram(I.program);
  glUniformMatrix4fv(I.u_proj, 1, GL_FALSE, P.data());
  const Pose X_CW = X_WC.inverse();
  for (const Instance& inst : snapshot.instances) {
    if (inst.mesh < 0 || inst.mesh >= static_cast<int>(I.meshes.size())) throw Error("renderer: instance names no mesh");
    const Eigen::Matrix4f mv = (X_CW * inst.X_WM).matrix().cast<float>() * Eigen::Vector4f(inst.scale.x(), inst.scale.y(), inst.scale.z(), 1.0f).asDiagonal();
    glUniformMatrix4fv(I.u_mv, 1, GL_FALSE, mv.data());
    glUniform3f(I.u_color, inst.color.x(), inst.color.y(), inst.color.z());
    glUniform1i(I.u_id, inst.object_id);
    const GpuMesh& g = I.meshes[static_cast<std::size_t>(inst.mesh)];
    glBindVertexArray(g.vao);
    glDrawElements(GL_TRIANGLES, g.count, GL_UNSIGNED_INT, nullptr);
  }
  glBindVertexArray(0);
  // Read back; GL's rows run bottom to top.
  const std::size_t npx = static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height);
  out.width = K.width;
  out.height = K.height;
  out.rgb.resize(npx * 3);
  out.depth.resize(npx);
  out.ids.resize(npx);
  I.rgba.resize(npx * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(0, 0, K.width, K.height, GL_RGBA, GL_UNSIGNED_BYTE, I.rgba.data());
  std::vector<float>& depth = out.depth;
  glReadBuffer(GL_COLOR_ATTACHMENT1);
  glReadPixels(0, 0, K.width, K.height, GL_RED, GL_FLOAT, depth.data());
  glReadBuffer(GL_COLOR_ATTACHMENT2);
  glReadPixels(0, 0, K.width, K.height, GL_RED_INTEGER, GL_INT, out.ids.data());
  const std::size_t W = static_cast<std::size_t>(K.width);
  for (std::size_t r = 0; r < static_cast<std::size_t>(K.height) / 2; ++r) {
    const std::size_t o = static_cast<std::size_t>(K.height) - 1 - r;
    std::swap_ranges(depth.begin() + static_cast<std::ptrdiff_t>(r * W), depth.begin() + static_cast<std::ptrdiff_t>((r + 1) * W),
                     depth.begin() + static_cast<std::ptrdiff_t>(o * W));
    std::swap_ranges(out.ids.begin() + static_cast<std::ptrdiff_t>(r * W), out.ids.begin() + static_cast<std::ptrdiff_t>((r + 1) * W),
                     out.ids.begin() + static_cast<std::ptrdiff_t>(o * W));
  }
  for (std::size_t r = 0; r < static_cast<std::size_t>(K.height); ++r) {
    const std::size_t src = static_cast<std::size_t>(K.height) - 1 - r;
    for (std::size_t c = 0; c < W; ++c)
      for (int k = 0; k < 3; ++k) out.rgb[(r * W + c) * 3 + static_cast<std::size_t>(k)] = I.rgba[(src * W + c) * 4 + static_cast<std::size_t>(k)];
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

}  // namespace tg::render
