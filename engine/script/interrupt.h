#pragma once
// Ctrl-C: the command line's SIGINT handler raises this flag; long runs (sweeps, the GA) stop at
// the next episode boundary and keep what they computed. The one process-wide flag, because a
// signal handler can reach nothing else.
namespace tg::script {

void request_interrupt();
bool interrupted();
void clear_interrupt();

}  // namespace tg::script
