// Reports from Lua: tg.markdown() -> a Markdown document (engine/report) that a scene fills with
// its wording and writes once: md:heading(level, text), md:paragraph{lines}, md:bullets{items},
// md:table(header, rows), md:text(), md:write(file).
#include <cmath>
#include <cstdio>

#include "report/markdown.h"
#include "script/lua_support.h"

namespace tg::script {
namespace {

constexpr const char* kMarkdown = "tg.Markdown";

report::Markdown& check_md(lua_State* L, int i) { return *static_cast<report::Markdown*>(luaL_checkudata(L, i, kMarkdown)); }

// A cell or line: a string as it is, an integer as one, any other number with three decimals.
std::string cell(lua_State* L, int index, const char* what) {
  if (lua_type(L, index) == LUA_TSTRING) return lua_tostring(L, index);
  if (lua_isinteger(L, index)) return std::to_string(lua_tointeger(L, index));
  if (lua_type(L, index) == LUA_TNUMBER) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3f", lua_tonumber(L, index));
    return buf;
  }
  throw Error(std::string(what) + " must be a string or a number, not " + luaL_typename(L, index));
}

std::vector<std::string> strings(lua_State* L, int index, const char* what) {
  luaL_checktype(L, index, LUA_TTABLE);
  std::vector<std::string> out;
  const int n = static_cast<int>(luaL_len(L, index));
  for (int i = 1; i <= n; ++i) {
    lua_geti(L, index, i);
    out.push_back(cell(L, lua_gettop(L), (std::string(what) + " " + std::to_string(i)).c_str()));
    lua_pop(L, 1);
  }
  return out;
}

int l_markdown(lua_State* L) {
  new_box<report::Markdown>(L, kMarkdown);
  return 1;
}

int md_heading(lua_State* L) {
  check_md(L, 1).heading(static_cast<int>(luaL_checkinteger(L, 2)), luaL_checkstring(L, 3));
  return 0;
}

// md:paragraph{lines} or md:paragraph(text)
int md_paragraph(lua_State* L) {
  report::Markdown& md = check_md(L, 1);
  if (lua_type(L, 2) == LUA_TSTRING) md.paragraph({lua_tostring(L, 2)});
  else md.paragraph(strings(L, 2, "md:paragraph line"));
  return 0;
}

int md_bullets(lua_State* L) {
  check_md(L, 1).bullets(strings(L, 2, "md:bullets item"));
  return 0;
}

int md_table(lua_State* L) {
  report::Markdown& md = check_md(L, 1);
  const std::vector<std::string> header = strings(L, 2, "md:table header cell");
  luaL_checktype(L, 3, LUA_TTABLE);
  std::vector<std::vector<std::string>> rows;
  for (int r = 1; r <= static_cast<int>(luaL_len(L, 3)); ++r) {
    lua_geti(L, 3, r);
    rows.push_back(strings(L, lua_gettop(L), ("md:table row " + std::to_string(r) + " cell").c_str()));
    lua_pop(L, 1);
  }
  md.table(header, rows);
  return 0;
}

int md_text(lua_State* L) {
  lua_pushstring(L, check_md(L, 1).text().c_str());
  return 1;
}

int md_write(lua_State* L) {
  check_md(L, 1).write(writable_path(L, luaL_checkstring(L, 2), "md:write"));
  return 0;
}

}  // namespace

void open_report_bindings(lua_State* L) {
  lua_pushcfunction(L, guarded<l_markdown>);
  lua_setfield(L, -2, "markdown");
  const luaL_Reg methods[] = {{"heading", guarded<md_heading>}, {"paragraph", guarded<md_paragraph>},
                              {"bullets", guarded<md_bullets>}, {"table", guarded<md_table>},
                              {"text", guarded<md_text>},       {"write", guarded<md_write>},
                              {nullptr, nullptr}};
  define_type(L, kMarkdown, methods, gc_box<report::Markdown>);
}

}  // namespace tg::script
