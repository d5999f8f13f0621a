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

geometry::FitParams check_fit(lua_State* L, int index, const char* fn) {
  geometry::FitParams p;
  if (lua_isnoneornil(L, index)) return p;
  luaL_checktype(L, index, LUA_TTABLE);
  p.r_init = get_number(L, index, "r_init", p.r_init, fn);
  p.r_step = get_number(L, index, "r_step", p.r_step, fn);
  p.n_max = static_cast<int>(get_number(L, index, "n_max", p.n_max, fn));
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
  const geometry::FitResult r = geometry::fit_volume(pts, check_fit(L, 2, "tg.fit_volume"));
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
  geometry::TrackParams p;
  if (!lua_isnoneornil(L, 1)) {
    const char* fn = "tg.tracker";
    p.fit = check_fit(L, 1, fn);
    p.match_distance = get_number(L, 1, "match_distance", p.match_distance, fn);
    p.drop_distance = get_number(L, 1, "drop_distance", p.drop_distance, fn);
    p.max_missed = static_cast<int>(get_number(L, 1, "max_missed", p.max_missed, fn));
  }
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

std::vector<double> number_list(lua_State* L, int table, const char* key, const char* fn) {
  lua_getfield(L, table, key);
  const std::string what = std::string(fn) + " " + key;
  VecX v = check_vector(L, -1, -1, what.c_str());
  lua_pop(L, 1);
  return std::vector<double>(v.data(), v.data() + v.size());
}

// tg.plot{file, title, xlabel, ylabel, ylabel_right, series = {{name, x, y, markers, line, right}, ...}}
int l_plot(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const char* fn = "tg.plot";
  report::Plot p;
  const std::string file = get_string(L, 1, "file", "", fn);
  if (file.empty()) throw Error("tg.plot: needs a file name (file = \"plot.png\")");
  p.title = get_string(L, 1, "title", "", fn);
  p.xlabel = get_string(L, 1, "xlabel", "", fn);
  p.ylabel = get_string(L, 1, "ylabel", "", fn);
  p.ylabel_right = get_string(L, 1, "ylabel_right", "", fn);
  if (lua_getfield(L, 1, "series") != LUA_TTABLE) throw Error("tg.plot: needs series = {{name =, x =, y =}, ...}");
  const int n = static_cast<int>(luaL_len(L, -1));
  for (int i = 1; i <= n; ++i) {
    lua_geti(L, -1, i);
    const int t = lua_gettop(L);
    if (!lua_istable(L, t)) throw Error("tg.plot: series " + std::to_string(i) + " must be a table");
    report::Series s;
    s.name = get_string(L, t, "name", "series " + std::to_string(i), fn);
    s.x = number_list(L, t, "x", fn);
    s.y = number_list(L, t, "y", fn);
    s.markers = get_bool(L, t, "markers", false, fn);
    s.line = get_bool(L, t, "line", true, fn);
    s.right_axis = get_bool(L, t, "right", false, fn);
    p.series.push_back(std::move(s));
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
  report::write_png(p, file);
  return 0;
}

// tg.heatmap{file, title, xlabel, ylabel, value_label, x = {...}, y = {...},
//            values = {{row for y[1]}, ...}, markers = {{x, y, label}, ...}}
int l_heatmap(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const char* fn = "tg.heatmap";
  report::Heatmap h;
  const std::string file = get_string(L, 1, "file", "", fn);
  if (file.empty()) throw Error("tg.heatmap: needs a file name");
  h.title = get_string(L, 1, "title", "", fn);
  h.xlabel = get_string(L, 1, "xlabel", "", fn);
  h.ylabel = get_string(L, 1, "ylabel", "", fn);
  h.value_label = get_string(L, 1, "value_label", "", fn);
  h.x = number_list(L, 1, "x", fn);
  h.y = number_list(L, 1, "y", fn);
  if (lua_getfield(L, 1, "values") != LUA_TTABLE) throw Error("tg.heatmap: needs values = {{...}, ...}");
  for (int r = 1; r <= static_cast<int>(luaL_len(L, -1)); ++r) {
    lua_geti(L, -1, r);
    // NaN cells arrive as 0/0 numbers; nil is not allowed inside a Lua list.
    const VecX v = check_vector(L, -1, -1, "tg.heatmap row");
    h.values.emplace_back(v.data(), v.data() + v.size());
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
  if (lua_getfield(L, 1, "markers") == LUA_TTABLE)
    for (int m = 1; m <= static_cast<int>(luaL_len(L, -1)); ++m) {
      lua_geti(L, -1, m);
      const int t = lua_gettop(L);
      h.markers.push_back({get_number(L, t, "x", 0, fn), get_number(L, t, "y", 0, fn), get_string(L, t, "label", "", fn)});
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
