#include "model/bvh.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "core/error.h"
#include "core/json.h"

namespace tg::model {
namespace {

// Whitespace-separated words with their line numbers.
class Tokens {
 public:
  Tokens(const std::string& text, const std::string& source) : text_(text), source_(source) {}

  bool done() {
    skip();
    return pos_ >= text_.size();
  }
  std::string next(const char* expected) {
    skip();
    if (pos_ >= text_.size()) fail(std::string("unexpected end of file, expected ") + expected);
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
    return text_.substr(start, pos_ - start);
  }
  void expect(const std::string& word) {
    const std::string w = next(("'" + word + "'").c_str());
    if (w != word) fail("expected '" + word + "', found '" + w + "'");
  }
  double number(const char* what) {
    const std::string w = next(what);
    char* end = nullptr;
    const double v = std::strtod(w.c_str(), &end);
    if (end == w.c_str() || *end != '\0') fail(std::string("expected ") + what + ", found '" + w + "'");
    if (!std::isfinite(v)) fail(std::string(what) + " is not finite ('" + w + "')");
    return v;
  }
  // The rest of the current line (for names with spaces) without surrounding blanks.
  std::size_t remaining() const { return pos_ < text_.size() ? text_.size() - pos_ : 0; }
  std::string rest_of_line() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t')) ++pos_;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n' && text_[pos_] != '\r') ++pos_;
    std::string s = text_.substr(start, pos_ - start);
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
    return s;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(source_ + ":" + std::to_string(line_) + ": " + what);
  }
  int line() const { return line_; }

 private:
  void skip() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  const std::string& text_;
  const std::string& source_;
  std::size_t pos_ = 0;
  int line_ = 1;
};

BvhChannel channel_of(Tokens& t, const std::string& w) {
  if (w == "Xposition") return BvhChannel::Xposition;
  if (w == "Yposition") return BvhChannel::Yposition;
  if (w == "Zposition") return BvhChannel::Zposition;
  if (w == "Xrotation") return BvhChannel::Xrotation;
  if (w == "Yrotation") return BvhChannel::Yrotation;
  if (w == "Zrotation") return BvhChannel::Zrotation;
  t.fail("unknown channel '" + w + "' (expected X/Y/Z position or rotation)");
}

void parse_joint(Tokens& t, BvhClip& clip, int parent, const std::string& name, bool end_site) {
  int depth = 0;
  for (int p = parent; p >= 0; p = clip.joints[static_cast<std::size_t>(p)].parent) ++depth;
  if (depth > 128) t.fail("the joint hierarchy is nested deeper than 128 levels");
  const int self = static_cast<int>(clip.joints.size());
  clip.joints.push_back({});
  clip.joints.back().name = name;
  clip.joints.back().parent = parent;
  t.expect("{");
  t.expect("OFFSET");
  Vec3 offset;
  for (int k = 0; k < 3; ++k) offset[k] = t.number("an OFFSET value");
  clip.joints[static_cast<std::size_t>(self)].offset = offset;
  if (!end_site) {
    t.expect("CHANNELS");
    const double n = t.number("a channel count");
    if (n < 0 || n > 6 || n != std::floor(n)) t.fail("a channel count must be 0..6");
    clip.joints[static_cast<std::size_t>(self)].first_channel = clip.channel_count;
    for (int k = 0; k < static_cast<int>(n); ++k)
      clip.joints[static_cast<std::size_t>(self)].channels.push_back(channel_of(t, t.next("a channel name")));
    clip.channel_count += static_cast<int>(n);
  }
  for (;;) {
    const std::string w = t.next("JOINT, End Site or '}'");
    if (w == "}") return;
    if (end_site) t.fail("an End Site has no children, found '" + w + "'");
    if (w == "JOINT") {
      const std::string child = t.rest_of_line();
      if (child.empty()) t.fail("JOINT needs a name");
      if (clip.find(child) >= 0) t.fail("joint '" + child + "' is defined twice");
      parse_joint(t, clip, self, child, false);
    } else if (w == "End") {
      t.expect("Site");
      parse_joint(t, clip, self, name + "_end", true);
    } else {
      t.fail("expected JOINT, End Site or '}', found '" + w + "'");
    }
  }
}

Mat3 axis_rotation(BvhChannel c, double deg) {
  const double a = deg * M_PI / 180.0;
  switch (c) {
    case BvhChannel::Xrotation: return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix();
    case BvhChannel::Yrotation: return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix();
    default: return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix();
  }
}

// Local transform of a joint in one frame: translate by offset (+ position channels), then
// the rotation channels in the order they are listed.
Pose local_pose(const BvhClip& clip, const BvhJoint& j, int frame) {
  const double* v = clip.values.data() + static_cast<std::size_t>(frame) * static_cast<std::size_t>(clip.channel_count) +
                    j.first_channel;
  Vec3 p = j.offset;
  Mat3 R = Mat3::Identity();
  for (std::size_t k = 0; k < j.channels.size(); ++k) {
    switch (j.channels[k]) {
      case BvhChannel::Xposition: p.x() += v[k]; break;
      case BvhChannel::Yposition: p.y() += v[k]; break;
      case BvhChannel::Zposition: p.z() += v[k]; break;
      default: R = R * axis_rotation(j.channels[k], v[k]);
    }
  }
  return make_pose(p, R);
}

}  // namespace

int BvhClip::find(const std::string& name) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

BvhClip parse_bvh(const std::string& text, const std::string& source) {
  Tokens t(text, source);
  BvhClip clip;
  clip.source = source;
  if (t.done()) t.fail("empty file, expected HIERARCHY");
  t.expect("HIERARCHY");
  t.expect("ROOT");
  const std::string root = t.rest_of_line();
  if (root.empty()) t.fail("ROOT needs a name");
  parse_joint(t, clip, -1, root, false);
  const std::string w = t.next("MOTION");
  if (w == "ROOT") t.fail("only one ROOT is supported");
  if (w != "MOTION") t.fail("expected MOTION, found '" + w + "'");
  t.expect("Frames:");
  const double frames = t.number("a frame count");
  if (frames < 1 || frames != std::floor(frames) || frames > 1e7) t.fail("the frame count must be a positive integer");
  t.expect("Frame");
  t.expect("Time:");
  clip.frame_time = t.number("a frame time");
  if (!(clip.frame_time > 0.0)) t.fail("the frame time must be > 0 s");
  clip.frame_count = static_cast<int>(frames);
  // Every value takes at least a byte of what follows: a count the file cannot hold is an error
  // before anything is allocated for it (a short file's exact error comes from the frames).
  const double values = frames * static_cast<double>(clip.channel_count);
  if (values > static_cast<double>(t.remaining()))
    t.fail("the header declares " + std::to_string(clip.frame_count) + " frames of " + std::to_string(clip.channel_count) +
           " values, more than the " + std::to_string(t.remaining()) + " bytes after it can hold (the file is cut short or the count is wrong)");
  clip.values.resize(static_cast<std::size_t>(clip.frame_count) * static_cast<std::size_t>(clip.channel_count));
  std::size_t k = 0;
  for (int f = 0; f < clip.frame_count; ++f) {
    for (int c = 0; c < clip.channel_count; ++c) {
      if (t.done())
        t.fail("frame " + std::to_string(f + 1) + " of " + std::to_string(clip.frame_count) + " has " + std::to_string(c) +
               " of " + std::to_string(clip.channel_count) + " values (the file ends early)");
      clip.values[k++] = t.number("a channel value");
    }
  }
  if (!t.done())
    t.fail("more values than " + std::to_string(clip.frame_count) + " frames of " + std::to_string(clip.channel_count) +
           " channels");
  return clip;
}

BvhClip load_bvh(const std::string& path) {
  return parse_bvh(read_text_file(path, "a BVH clip", std::uintmax_t{1} << 30), path);
}

void bvh_positions(const BvhClip& clip, double t, std::vector<Vec3>& positions, std::vector<Pose>& scratch) {
  TG_ASSERT(positions.size() == clip.joints.size() && scratch.size() == clip.joints.size(), "bvh_positions: buffer sizes");
  const double s = std::clamp(clip.frame_time > 0 ? t / clip.frame_time : 0.0, 0.0, static_cast<double>(clip.frame_count - 1));
  const int f0 = std::min(static_cast<int>(std::floor(s)), clip.frame_count - 1);
  const int f1 = std::min(f0 + 1, clip.frame_count - 1);
  const double w = s - f0;
  for (std::size_t i = 0; i < clip.joints.size(); ++i) {
    const BvhJoint& j = clip.joints[i];
    const Pose A = local_pose(clip, j, f0);
    Pose X = A;
    if (f1 != f0 && w > 0.0) {
      const Pose B = local_pose(clip, j, f1);
      const Quat qa(A.linear()), qb(B.linear());
      X = make_pose((1.0 - w) * A.translation() + w * B.translation(), qa.slerp(w, qb).toRotationMatrix());
    }
    scratch[i] = j.parent < 0 ? X : scratch[static_cast<std::size_t>(j.parent)] * X;
    positions[i] = scratch[i].translation();
  }
}

}  // namespace tg::model
