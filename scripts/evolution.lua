-- What the optimizers (ga.lua, cmaes.lua) share: their options over the defaults, the gene
-- checks, copies of individuals and an individual's genes as scene parameters.
local M = {}

-- `opts` over `defaults`, and the genes checked (`who` names the optimizer in messages).
function M.options(who, defaults, opts)
  local o = {}
  for k, v in pairs(defaults) do o[k] = v end
  for k, v in pairs(opts) do o[k] = v end
  local genes = assert(o.genes, who .. ": genes needed")
  assert(#genes > 0, who .. ": at least one gene")
  for _, g in ipairs(genes) do assert(g.lo and g.hi and g.lo <= g.hi, who .. ": gene " .. tostring(g.name) .. " needs lo <= hi") end
  return o, genes
end

-- A copy of an individual ({genes, result}): its own genes, the same result.
function M.copy(ind)
  local c = { genes = {}, result = ind.result }
  for i, g in ipairs(ind.genes) do c.genes[i] = g end
  return c
end

-- Gene values (in gene order) as {name = value}.
function M.params(genes, values)
  local p = {}
  for i, g in ipairs(genes) do p[g.name] = values[i] end
  return p
end

-- Whether Ctrl-C or a time limit asked the run to stop (false outside twinguard).
function M.interrupted()
  return tg ~= nil and tg.interrupted ~= nil and tg.interrupted()
end

-- `evaluate(params)`'s results, or nil when the batch was cut short (an interrupted result, or
-- the run asked to stop): then nothing of it is kept, and --resume evaluates it again, whole.
function M.evaluate(evaluate, params)
  local results = evaluate(params)
  for k = 1, #params do
    if results[k].interrupted then return nil end
  end
  if M.interrupted() then return nil end
  return results
end

return M
