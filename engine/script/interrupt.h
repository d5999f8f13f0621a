#pragma once
// Ctrl-C: the command line's SIGINT (and SIGTERM) handler raises this flag; long runs (sweeps,
// the GA) stop at the next episode boundary and keep what they computed. The one process-wide
// flag, because a signal handler can reach nothing else.
namespace tg::script {

// `terminate`: the request came from SIGTERM rather than Ctrl-C (SIGINT).
void request_interrupt(bool terminate = false);
bool interrupted();
void clear_interrupt();
// "Ctrl-C" or "SIGTERM": what asked for the last interrupt, for messages.
const char* interrupt_cause();

}  // namespace tg::script
