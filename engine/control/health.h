#pragma once
// The health of the perception that feeds a safety layer (the watchdog's verdict, read by the
// speed and separation monitor): fresh data, stale data (no fresh frame set within the bound,
// or a camera's frames frozen or late), or lost (a camera that sees the work area delivers
// nothing usable).
namespace tg::control {

enum class PerceptionHealth { Fresh, Stale, Lost };

inline const char* health_name(PerceptionHealth h) {
  switch (h) {
    case PerceptionHealth::Fresh: return "fresh";
    case PerceptionHealth::Stale: return "stale";
    case PerceptionHealth::Lost: return "lost";
  }
  return "?";
}

}  // namespace tg::control
