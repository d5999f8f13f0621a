-- Writing Lua values as JSON (strings escaped by the engine's JSON writer: control characters,
-- and invalid UTF-8 replaced) and as Lua source (for reading by eye), and CSV fields.
local M = {}

local function sorted_keys(t)
  local keys = {}
  for k in pairs(t) do keys[#keys + 1] = k end
  table.sort(keys, function(a, b)
    if type(a) == type(b) then return a < b end
    return type(a) == "number"
  end)
  return keys
end

local function is_array(t)
  local n = #t
  for k in pairs(t) do
    if type(k) ~= "number" or k < 1 or k > n or math.type(k) ~= "integer" then return false end
  end
  return true
end

local function number_text(x)
  if x ~= x or x == math.huge or x == -math.huge then return nil end
  if math.type(x) == "integer" then return tostring(x) end
  return string.format("%.17g", x)
end

function M.json(v, indent)
  indent = indent or ""
  local t = type(v)
  if t == "number" then return number_text(v) or "null" end
  if t == "boolean" then return tostring(v) end
  if t == "string" then return tg.json_quote(v) end
  if t ~= "table" then return "null" end
  local inner = indent .. "  "
  local parts = {}
  if is_array(v) then
    if #v == 0 then return "[]" end
    for _, x in ipairs(v) do parts[#parts + 1] = inner .. M.json(x, inner) end
    return "[\n" .. table.concat(parts, ",\n") .. "\n" .. indent .. "]"
  end
  for _, k in ipairs(sorted_keys(v)) do parts[#parts + 1] = inner .. tg.json_quote(tostring(k)) .. ": " .. M.json(v[k], inner) end
  if #parts == 0 then return "{}" end
  return "{\n" .. table.concat(parts, ",\n") .. "\n" .. indent .. "}"
end

function M.lua(v, indent)
  indent = indent or ""
  local t = type(v)
  if t == "number" then
    if v ~= v then return "0/0" end
    if v == math.huge then return "math.huge" end
    if v == -math.huge then return "-math.huge" end
    return number_text(v)
  end
  if t == "boolean" then return tostring(v) end
  if t == "string" then return string.format("%q", v) end
  if t ~= "table" then return "nil" end
  local inner = indent .. "  "
  local parts = {}
  for _, k in ipairs(sorted_keys(v)) do
    local key = type(k) == "number" and ("[" .. k .. "]") or ("[" .. string.format("%q", k) .. "]")
    parts[#parts + 1] = inner .. key .. " = " .. M.lua(v[k], inner)
  end
  return "{\n" .. table.concat(parts, ",\n") .. "\n" .. indent .. "}"
end

-- One CSV field (RFC 4180): as it is, or in double quotes with its quotes doubled when it holds
-- a comma, a double quote or a line break.
function M.csv_field(text)
  text = tostring(text)
  if text:find('[,"\r\n]') then return '"' .. text:gsub('"', '""') .. '"' end
  return text
end

-- A CSV record of the given fields (strings, or anything tostring turns into one).
function M.csv_row(fields)
  local out = {}
  for i, f in ipairs(fields) do out[i] = M.csv_field(f) end
  return table.concat(out, ",")
end

function M.write(path, text) tg.write_file(path, text) end

-- JSON has no NaN or infinity: state files keep them as the strings "nan", "inf", "-inf"
-- (encode_nonfinite) and read them back as numbers (decode_nonfinite), in nested tables too.
function M.encode_nonfinite(v)
  if type(v) == "number" and (v ~= v or v == math.huge or v == -math.huge) then
    return v ~= v and "nan" or (v > 0 and "inf" or "-inf")
  end
  if type(v) == "table" then
    local o = {}
    for k, x in pairs(v) do o[k] = M.encode_nonfinite(x) end
    return o
  end
  return v
end

function M.decode_nonfinite(v)
  if v == "nan" then return 0 / 0 elseif v == "inf" then return math.huge elseif v == "-inf" then return -math.huge end
  if type(v) == "table" then
    local o = {}
    for k, x in pairs(v) do o[k] = M.decode_nonfinite(x) end
    return o
  end
  return v
end

return M
