#include "script/interrupt.h"

#include <atomic>

namespace tg::script {
namespace {
std::atomic<bool> g_interrupted{false};
}

void request_interrupt() { g_interrupted.store(true); }
bool interrupted() { return g_interrupted.load(); }
void clear_interrupt() { g_interrupted.store(false); }

}  // namespace tg::script
