// Lua functions over volumes: distances, hulls, Algorithm 1, tracking, and plots.
// A volume in Lua is a table {points = {{x, y, z}, ...}, radius = r}.

#include "geometry/distance.h"
#include "geometry/fit_volume.h"
#include "geometry/tracker.h"
#include "report/plot.h"
#include "script/lua_support.h"

namespace tg::script {
namespace {

constexpr const char* kTracker = "tg.Tracker";

constexpr double kMaxCoordinate = 1e9;  // m

std::vector<Vec3> check_points(lua_State* L, int index, const char* fn) {
  index = lua_absindex(L, index);
  if (!lua_istable(L, index)) throw Error(std::string(fn) + ": expected a list of points {{x, y, z}, ...}");
  const int n = static_cast<int>(luaL_len(L, index));
  std::vector<Vec3> pts;
  pts.reserve(static_cast<std::size_t>(n));
  for (int i = 1; i <= n; ++i) {
    lua_geti(L, index, i);
    const std::string what = std::string(fn) + " point " + std::to_string(i);
    pts.push_back(check_vector(L, -1, 3, what.c_str()));
    lua_pop(L, 1);
    // Squared norms overflow near 1e154 (two points 2e200 apart would read as touching): a
    // coordinate beyond a million kilometres is an error, not geometry.
    const Vec3& p = pts.back();
    if (p.allFinite() && p.cwiseAbs().maxCoeff() > kMaxCoordinate)
      throw Error(what + ": coordinate " + number_text(p.cwiseAbs().maxCoeff()) +
                  " m is beyond the +-1e9 m that distances are computed in");
  }
  return pts;
}

void push_points(lua_State* L, const std::vector<Vec3>& pts) {
  lua_createtable(L, static_cast<int>(pts.size()), 0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    push_vec3(L, pts[i]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
}

geometry::Volume check_volume(lua_State* L, int index, const char* fn) {
  index = lua_absindex(L, index);
  if (!lua_istable(L, index)) throw Error(std::string(fn) + ": expected a volume {points = {...}, radius = r}");
  geometry::Volume v;
  lua_getfield(L, index, "points");
  v.points = check_points(L, -1, fn);
  lua_pop(L, 1);
  v.radius = get_number(L, index, "radius", 0.0, fn);
  if (v.radius < 0.0) throw Error(std::string(fn) + ": radius must be >= 0");
  if (v.radius > kMaxCoordinate) throw Error(std::string(fn) + ": radius beyond the +-1e9 m that distances are computed in");
  if (v.points.empty()) throw Error(std::string(fn) + ": a volume needs at least one point");
  for (const Vec3& p : v.points)
    if (!p.allFinite()) throw Error(std::string(fn) + ": volume points must be finite");
  return v;
}

void push_volume(lua_State* L, const geometry::Volume& v) {
  lua_createtable(L, 0, 2);
  push_points(L, v.points);
  lua_setfield(L, -2, "points");
  lua_pushnumber(L, v.radius);
  lua_setfield(L, -2, "radius");
}

// Algorithm 1's parameters (defaults: geometry::FitParams).
constexpr Option kFitOptions[] = {
    {"r_init", Opt::Number, "initial radius (m)"},
    {"r_step", Opt::Number, "radius step per pass (m)"},
    {"n_max", Opt::Integer, "most points in the volume"},
};

constexpr Option kTrackOptions[] = {
    {"match_distance", Opt::Number, "a cluster within this of a track's centroid continues it (m)"},
    {"drop_distance", Opt::Number, "a track farther than this from every cluster is not matched (m)"},
    {"max_missed", Opt::Integer, "frames a track survives without a cluster"},
};

geometry::FitParams read_fit(const Options& o) {
  geometry::FitParams p;
  p.r_init = o.number("r_init", p.r_init);
  p.r_step = o.number("r_step", p.r_step);
  p.n_max = o.integer("n_max", p.n_max);
  geometry::validate(p);
  return p;
}

// tg.distance(a, b) -> {distance, point_a, point_b, normal, status, iterations}
int l_distance(lua_State* L) {
  const geometry::Volume a = check_volume(L, 1, "tg.distance"), b = check_volume(L, 2, "tg.distance");
  geometry::DistanceInput in;
  in.a = a.points;
  in.b = b.points;
  in.radius_a = a.radius;
  in.radius_b = b.radius;
  const auto o = geometry::distance(in);
  lua_createtable(L, 0, 6);
  lua_pushnumber(L, o.distance);
  lua_setfield(L, -2, "distance");
  push_vec3(L, o.point_a);
  lua_setfield(L, -2, "point_a");
  push_vec3(L, o.point_b);
  lua_setfield(L, -2, "point_b");
  push_vec3(L, o.normal);
  lua_setfield(L, -2, "normal");
  lua_pushstring(L, geometry::distance_status_name(o.status));
  lua_setfield(L, -2, "status");
  lua_pushinteger(L, o.iterations);
  lua_setfield(L, -2, "iterations");
  return 1;
}

// tg.hull(points) -> {vertices = {1-based indices}, facets, kind}
int l_hull(lua_State* L) {
  const auto pts = check_points(L, 1, "tg.hull");
  const geometry::Hull h = geometry::convex_hull(pts);
  lua_createtable(L, 0, 3);
  lua_createtable(L, static_cast<int>(h.vertices.size()), 0);
  for (std::size_t i = 0; i < h.vertices.size(); ++i) {
    lua_pushinteger(L, h.vertices[i] + 1);
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  lua_setfield(L, -2, "vertices");
  lua_pushinteger(L, h.facets);
  lua_setfield(L, -2, "facets");
  lua_pushstring(L, geometry::hull_kind_name(h.kind));
  lua_setfield(L, -2, "kind");
  return 1;
}

// tg.fit_volume(points, {r_init, r_step, n_max}) -> volume with passes, hull_vertices, hull_facets, hull_kind
int l_fit_volume(lua_State* L) {
  const auto pts = check_points(L, 1, "tg.fit_volume");
  const geometry::FitResult r = geometry::fit_volume(pts, read_fit(Options(L, 2, "tg.fit_volume", kFitOptions)));
  push_volume(L, r.volume);
  lua_pushinteger(L, r.passes);
  lua_setfield(L, -2, "passes");
  lua_pushinteger(L, r.hull_vertices);
  lua_setfield(L, -2, "hull_vertices");
  lua_pushinteger(L, r.hull_facets);
  lua_setfield(L, -2, "hull_facets");
  lua_pushstring(L, geometry::hull_kind_name(r.hull_kind));
  lua_setfield(L, -2, "hull_kind");
  return 1;
}

geometry::VolumeTracker& check_tracker(lua_State* L, int i) {
  return *static_cast<geometry::VolumeTracker*>(luaL_checkudata(L, i, kTracker));
}

void push_tracks(lua_State* L, const geometry::VolumeTracker& t) {
  lua_createtable(L, static_cast<int>(t.tracks().size()), 0);
  for (std::size_t i = 0; i < t.tracks().size(); ++i) {
    const auto& tr = t.tracks()[i];
    push_volume(L, tr.volume);
    lua_pushinteger(L, tr.id);
    lua_setfield(L, -2, "id");
    push_vec3(L, tr.centroid);
    lua_setfield(L, -2, "centroid");
    lua_pushinteger(L, tr.age);
    lua_setfield(L, -2, "age");
    lua_pushinteger(L, tr.missed);
    lua_setfield(L, -2, "missed");
    if (tr.cluster >= 0) {
      lua_pushinteger(L, tr.cluster + 1);
      lua_setfield(L, -2, "cluster");
    }
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
}

// tg.tracker{r_init, r_step, n_max, match_distance, drop_distance, max_missed} -> Tracker
int l_tracker(lua_State* L) {
  const Options o(L, 1, "tg.tracker", {kFitOptions, kTrackOptions});
  geometry::TrackParams p;
  p.fit = read_fit(o);
  p.match_distance = o.number("match_distance", p.match_distance);
  p.drop_distance = o.number("drop_distance", p.drop_distance);
  p.max_missed = o.integer("max_missed", p.max_missed);
  geometry::validate(p);
  void* mem = lua_newuserdatauv(L, sizeof(geometry::VolumeTracker), 0);
  new (mem) geometry::VolumeTracker(p);
  luaL_setmetatable(L, kTracker);
  return 1;
}

// tracker:update({cluster1_points, cluster2_points, ...}) -> tracks
int tracker_update(lua_State* L) {
  geometry::VolumeTracker& t = check_tracker(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  const int n = static_cast<int>(luaL_len(L, 2));
  std::vector<std::vector<Vec3>> clusters;
  for (int i = 1; i <= n; ++i) {
    lua_geti(L, 2, i);
    const std::string what = "tracker:update cluster " + std::to_string(i);
    clusters.push_back(check_points(L, -1, what.c_str()));
    lua_pop(L, 1);
  }
  std::vector<std::span<const Vec3>> spans(clusters.begin(), clusters.end());
  t.update(spans);
  push_tracks(L, t);
  return 1;
}

int tracker_tracks(lua_State* L) {
  push_tracks(L, check_tracker(L, 1));
  return 1;
}

int tracker_gc(lua_State* L) {
  static_cast<geometry::VolumeTracker*>(lua_touserdata(L, 1))->~VolumeTracker();
  return 0;
}

// Keys both figures share.
constexpr Option kFigureOptions[] = {
    {"file", Opt::String, "the PNG to write (required)"},
    {"title", Opt::String, "title above the plot"},
    {"xlabel", Opt::String, "label of the x axis"},
    {"ylabel", Opt::String, "label of the (left) y axis"},
    {"width", Opt::Integer, "image width (px; default 900)"},
    {"height", Opt::Integer, "image height (px; default 540 for a plot, 640 for a heatmap)"},
};

constexpr Option kPlotOptions[] = {
    {"ylabel_right", Opt::String, "label of the right axis"},
    {"series", Opt::Table, "the curves {{name, x, y, markers, line, right}, ...} (required)"},
};

constexpr Option kSeriesOptions[] = {
    {"name", Opt::String, "legend entry (default: series N)"},
    {"x", Opt::Numbers, "x values"},
    {"y", Opt::Numbers, "y values, as many as x"},
    {"markers", Opt::Bool, "mark each point"},
    {"line", Opt::Bool, "join the points", 1},
    {"right", Opt::Bool, "against the right axis"},
};

// tg.plot{file, title, xlabel, ylabel, ylabel_right, series = {{name, x, y, markers, line, right}, ...}}
int l_plot(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const Options o(L, 1, "tg.plot", {kFigureOptions, kPlotOptions});
  report::Plot p;
  const std::string file = writable_path(L, o.string("file"), "tg.plot");
  if (file.empty()) throw Error("tg.plot: needs a file name (file = \"plot.png\")");
  p.title = o.string("title");
  p.xlabel = o.string("xlabel");
  p.ylabel = o.string("ylabel");
  p.ylabel_right = o.string("ylabel_right");
  p.width = o.integer("width", p.width);
  p.height = o.integer("height", p.height);
  if (o.push("series") != LUA_TTABLE) throw Error("tg.plot: needs series = {{name =, x =, y =}, ...}");
  const int n = static_cast<int>(luaL_len(L, -1));
  for (int i = 1; i <= n; ++i) {
    lua_geti(L, -1, i);
    if (!lua_istable(L, -1)) throw Error("tg.plot: series " + std::to_string(i) + " must be a table");
    const Options so(L, -1, "tg.plot series " + std::to_string(i), kSeriesOptions);
    report::Series s;
    s.name = so.string("name", "series " + std::to_string(i));
    s.x = so.numbers("x");
    s.y = so.numbers("y");
    s.markers = so.boolean("markers");
    s.line = so.boolean("line");
    s.right_axis = so.boolean("right");
    p.series.push_back(std::move(s));
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
  report::write_png(p, file);
  return 0;
}

// tg.heatmap{file, title, xlabel, ylabel, value_label, x = {...}, y = {...},
//            values = {{row for y[1]}, ...}, markers = {{x, y, label}, ...}}
constexpr Option kHeatmapOptions[] = {
    {"value_label", Opt::String, "label of the colour scale"},
    {"x", Opt::Numbers, "column positions"},
    {"y", Opt::Numbers, "row positions"},
    {"values", Opt::Table, "{{row for y[1]}, ...} (required; NaN: no value)"},
    {"markers", Opt::Table, "labelled points {{x =, y =, label =}, ...}"},
};

constexpr Option kMarkerOptions[] = {
    {"x", Opt::Number, "x of the point"},
    {"y", Opt::Number, "y of the point"},
    {"label", Opt::String, "text beside it"},
};

int l_heatmap(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const Options o(L, 1, "tg.heatmap", {kFigureOptions, kHeatmapOptions});
  report::Heatmap h;
  const std::string file = o.string("file");
  if (file.empty()) throw Error("tg.heatmap: needs a file name");
  writable_path(L, file, "tg.heatmap");
  h.title = o.string("title");
  h.xlabel = o.string("xlabel");
  h.ylabel = o.string("ylabel");
  h.value_label = o.string("value_label");
  h.width = o.integer("width", h.width);
  h.height = o.integer("height", h.height);
  h.x = o.numbers("x");
  h.y = o.numbers("y");
  if (o.push("values") != LUA_TTABLE) throw Error("tg.heatmap: needs values = {{...}, ...}");
  for (int r = 1; r <= static_cast<int>(luaL_len(L, -1)); ++r) {
    lua_geti(L, -1, r);
    // NaN cells arrive as 0/0 numbers; nil is not allowed inside a Lua list.
    const VecX v = check_vector(L, -1, -1, "tg.heatmap row");
    h.values.emplace_back(v.data(), v.data() + v.size());
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
  if (o.push("markers") == LUA_TTABLE)
    for (int m = 1; m <= static_cast<int>(luaL_len(L, -1)); ++m) {
      lua_geti(L, -1, m);
      const Options mo(L, -1, "tg.heatmap marker " + std::to_string(m), kMarkerOptions);
      h.markers.push_back({mo.number("x"), mo.number("y"), mo.string("label")});
      lua_pop(L, 1);
    }
  lua_pop(L, 1);
  report::write_png(h, file);
  return 0;
}

}  // namespace

void open_geometry_bindings(lua_State* L) {
  const luaL_Reg fns[] = {{"distance", guarded<l_distance>},     {"hull", guarded<l_hull>},
                          {"fit_volume", guarded<l_fit_volume>}, {"tracker", guarded<l_tracker>},
                          {"plot", guarded<l_plot>},             {"heatmap", guarded<l_heatmap>},
                          {nullptr, nullptr}};
  luaL_setfuncs(L, fns, 0);
  const luaL_Reg methods[] = {{"update", guarded<tracker_update>}, {"tracks", guarded<tracker_tracks>}, {nullptr, nullptr}};
  define_type(L, kTracker, methods, tracker_gc);
}

// Exposed for bind_world.cpp (sim:obstacle_distances takes volume tables).
geometry::Volume lua_check_volume(lua_State* L, int index, const char* fn) { return check_volume(L, index, fn); }
void lua_push_volume(lua_State* L, const geometry::Volume& v) { push_volume(L, v); }

}  // namespace tg::script
