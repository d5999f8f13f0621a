#include "script/interrupt.h"

#include <atomic>

namespace tg::script {
namespace {
std::atomic<bool> g_interrupted{false};
std::atomic<bool> g_terminate{false};
}  // namespace

void request_interrupt(bool terminate) {
  g_terminate.store(terminate);
  g_interrupted.store(true);
}
bool interrupted() { return g_interrupted.load(); }
void clear_interrupt() { g_interrupted.store(false); }
const char* interrupt_cause() { return g_terminate.load() ? "SIGTERM" : "Ctrl-C"; }

}  // namespace tg::script
