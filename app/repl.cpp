#include "repl.h"

#include <editline/readline.h>

#include <cstdlib>
#include <iostream>
#include <memory>

#include "script/interrupt.h"
#include "script/runtime.h"

namespace tg::app {
namespace {

std::unique_ptr<script::Runtime> load(const std::string& scene, const std::string& root, std::uint64_t seed,
                                      std::ostream& out) {
  script::RunOptions o;
  o.scene_path = scene;
  o.root = root;
  o.seed = seed;
  o.tuning = true;
  // Ctrl-C ends the statement that runs (a loop in Lua, an episode), not the session.
  o.stop_on_interrupt = true;
  auto rt = std::make_unique<script::Runtime>(o);
  if (!scene.empty()) {
    try {
      rt->run();
    } catch (const Error& e) {
      out << e.what() << "\n";
      out << "(the scene did not load; fix it and call reload())\n";
    }
  }
  rt->run_string("require('repl').install()", "=repl");
  return rt;
}

// Reads one line: libedit on a terminal, std::getline otherwise. False at end of input.
bool read_line(const char* prompt, std::istream& in, std::ostream& out, bool interactive, std::string& line) {
  if (interactive) {
    char* s = readline(prompt);
    if (!s) return false;
    line = s;
    if (!line.empty()) add_history(s);
    std::free(s);
    return true;
  }
  out << prompt << std::flush;
  if (!std::getline(in, line)) return false;
  out << line << "\n";
  return true;
}

}  // namespace

int run_repl(const std::string& scene, const std::string& root, std::uint64_t seed, std::istream& in, std::ostream& out,
             bool interactive) {
  out << "twinguard repl" << (scene.empty() ? std::string() : " - " + scene) << "; help() lists what you can do\n";
  std::unique_ptr<script::Runtime> rt = load(scene, root, seed, out);
  std::string chunk, line;
  while (read_line(chunk.empty() ? "tg> " : "..> ", in, out, interactive, line)) {
    chunk += (chunk.empty() ? "" : "\n") + line;
    if (chunk == "exit" || chunk == "quit" || chunk == "exit()") break;
    // An expression prints its values, a statement just runs; unfinished input asks for more.
    std::string syntax;
    std::string code;
    if (rt->compiles("return " + chunk)) {
      code = "local __r = table.pack(" + chunk + ")\nfor i = 1, __r.n do print(__r[i]) end";
    } else if (rt->compiles(chunk, &syntax)) {
      code = chunk;
    } else if (syntax.find("<eof>") != std::string::npos) {
      continue;
    } else {
      out << syntax << "\n";
      chunk.clear();
      continue;
    }
    chunk.clear();
    script::clear_interrupt();  // a Ctrl-C at the prompt is not this statement's
    try {
      rt->run_string(code, "=stdin");
    } catch (const Error& e) {
      out << e.what() << "\n";
    }
    script::clear_interrupt();
    // reload(): a fresh runtime with the scene loaded again, the parameter values kept.
    try {
      if (rt->eval_string("return TG_RELOAD == true") == "true") {
        const std::string values = rt->eval_string("return require('serialize').lua(require('repl').values())");
        auto fresh = load(scene, root, seed, out);
        rt.swap(fresh);
        rt->run_string("require('repl').restore(" + values + ")", "=repl");
      }
    } catch (const Error& e) {
      out << e.what() << "\n";
    }
  }
  out << "\n";
  return 0;
}

}  // namespace tg::app
