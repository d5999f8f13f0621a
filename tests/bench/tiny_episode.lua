-- An episode that does almost nothing (a few microseconds of Lua): what the MPI dispatch
-- benchmark (tests/bench/mpi_dispatch.sh) runs, so that its time is the dispatch itself.
tg.param("a", { default = 0.5, min = 0, max = 1, tune = true })
tg.param("b", { default = 0.5, min = 0, max = 1, tune = true })
require("dual_arm").build { mode = "kinematic" }
tg.compile()
tg.episode(function(p)
  return { f = 1 - (p.a - 0.3) ^ 2 - (p.b - 0.6) ^ 2, subtasks = { a = 1 - math.abs(p.a - 0.3) } }
end)
