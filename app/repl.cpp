#include "repl.h"

#include <editline/readline.h>

#include <sys/select.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <memory>

#include "script/interrupt.h"
#include "script/runtime.h"

namespace tg::app {
namespace {

// The scene loaded with `sets` (NAME=VALUE lines, as --set gives them: what set() of a value the
// scene reads when it loads asks for).
std::unique_ptr<script::Runtime> load(const std::string& scene, const std::string& root, std::uint64_t seed,
                                      std::ostream& out, const std::string& sets = "") {
  script::RunOptions o;
  o.scene_path = scene;
  o.root = root;
  o.seed = seed;
  for (std::size_t at = 0; at < sets.size();) {
    const std::size_t end = std::min(sets.find('\n', at), sets.size());
    if (end > at) o.sets.push_back(sets.substr(at, end - at));
    at = end + 1;
  }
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
  // As a long string of a level its text does not close.
  std::string level;
  while (sets.find("]" + level + "]") != std::string::npos) level += "=";
  rt->run_string("require('repl').keep_load_sets([" + level + "[" + sets + "\n]" + level + "])", "=repl");
  return rt;
}

// The line that libedit's callback interface hands over (see read_line).
struct Pending {
  std::string* line = nullptr;
  bool done = false, eof = false;
};
Pending g_pending;

void on_line(char* s) {
  rl_callback_handler_remove();
  g_pending.done = true;
  if (!s) {
    g_pending.eof = true;
    return;
  }
  *g_pending.line = s;
  if (*s) add_history(s);
  std::free(s);
}

enum class Read { Line, End, Interrupted };

// Reads one line: libedit on a terminal, std::getline otherwise. On a terminal the wait for
// input polls the interrupt flag (select ends at a signal), so that a Ctrl-C at the prompt
// drops the line typed so far and asks again, as a shell does; before, libedit went on reading
// and a second Ctrl-C ended the session.
Read read_line(const char* prompt, std::istream& in, std::ostream& out, bool interactive, std::string& line) {
  if (interactive) {
    g_pending = {&line, false, false};
    rl_callback_handler_install(prompt, on_line);
    while (!g_pending.done) {
      fd_set fds;
      FD_ZERO(&fds);
      FD_SET(STDIN_FILENO, &fds);
      timeval tv{0, 100000};
      const int ready = select(STDIN_FILENO + 1, &fds, nullptr, nullptr, &tv);
      if (script::interrupted()) {
        script::clear_interrupt();
        rl_callback_handler_remove();
        out << "^C\n" << std::flush;
        return Read::Interrupted;
      }
      if (ready > 0) rl_callback_read_char();
    }
    return g_pending.eof ? Read::End : Read::Line;
  }
  out << prompt << std::flush;
  if (!std::getline(in, line)) return Read::End;
  out << line << "\n";
  return Read::Line;
}

}  // namespace

int run_repl(const std::string& scene, const std::string& root, std::uint64_t seed, std::istream& in, std::ostream& out,
             bool interactive) {
  out << "twinguard repl" << (scene.empty() ? std::string() : " - " + scene) << "; help() lists what you can do\n";
  std::unique_ptr<script::Runtime> rt = load(scene, root, seed, out);
  std::string chunk, line;
  for (;;) {
    const Read got = read_line(chunk.empty() ? "tg> " : "..> ", in, out, interactive, line);
    if (got == Read::End) break;
    if (got == Read::Interrupted) {  // the statement typed so far is dropped
      chunk.clear();
      continue;
    }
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
        const std::string sets = rt->eval_string("return require('repl').load_sets()");
        rt->run_string("TG_RELOAD = nil", "=repl");  // a load that fails is not tried again on every line
        auto fresh = load(scene, root, seed, out, sets);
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
