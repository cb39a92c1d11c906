"""A sandboxed Lua runtime for FDL scripts (lupa, Lua 5.4).

FDL files are Lua so that scenes may compute their tables, but a scene file must not touch the
file system, run programs, reach Python, or hang the engine. Scripts run in a fresh runtime with:

- an environment holding only pure functions (no ``os``, ``io``, ``require``, ``package``,
  ``debug``, ``dofile``, ``loadfile``, ``coroutine``, ``collectgarbage``, ``string.dump``, no
  ``python`` bridge), and ``load`` restricted to text chunks inside the same environment;
- a memory cap (lupa's allocator limit) and an instruction budget plus a wall-clock limit,
  enforced by a count hook installed before ``debug`` is hidden.

Results come back as plain Python values: tables with keys 1..n become lists, other tables dicts.
"""

from __future__ import annotations

import os

import lupa.lua54 as lupa

from .errors import FDLScriptError

MAX_MEMORY = 64 * 1024 * 1024         # bytes
MAX_INSTRUCTIONS = 200_000_000        # VM instructions per script
MAX_SECONDS = 1.0                     # wall clock per script
_HOOK_EVERY = 10_000                  # instructions between hook calls
# Lua cuts chunk names to 60 characters, so scripts run under a short name mapped back to the file.
CHUNKNAME = "=FDL"

# Runs once in the unrestricted runtime: builds the sandbox environment from a whitelist and
# returns run(source, chunkname) that executes a chunk in it under the count hook.
_BOOTSTRAP = r"""
local sethook, getinfo, clock = debug.sethook, debug.getinfo, os.clock
local load, pcall, error, tostring, type, pairs = load, pcall, error, tostring, type, pairs
local max_count, max_seconds, every = ...

local env = {}
for _, name in ipairs({"assert", "error", "ipairs", "next", "pairs", "pcall", "rawequal", "rawget",
    "rawlen", "rawset", "select", "setmetatable", "getmetatable", "tonumber", "tostring", "type",
    "xpcall", "_VERSION"}) do
  env[name] = _G[name]
end
for _, lib in ipairs({"math", "table", "utf8", "string"}) do
  local copy = {}
  for k, v in pairs(_G[lib]) do copy[k] = v end
  env[lib] = copy
end
env.string.dump = nil
getmetatable("").__index = env.string     -- ("x"):dump() must not reach the real library
env._G = env

-- Once a limit is hit, no pcall/xpcall inside the script may swallow the abort.
local aborted = nil
local pack, unpack = table.pack, table.unpack
local function rethrow(r)
  if aborted then error(aborted, 0) end
  return unpack(r, 1, r.n)
end
env.pcall = function(...) return rethrow(pack(pcall(...))) end
env.xpcall = function(f, handler, ...)
  return rethrow(pack(xpcall(f, function(e) if aborted then return e end return handler(e) end, ...)))
end
env.load = function(chunk, name, mode, _)
  if type(chunk) ~= "string" then error("load: only source strings can be loaded in FDL", 2) end
  if chunk:byte(1) == 27 then error("load: binary (precompiled) chunks are not allowed in FDL", 2) end
  return load(chunk, name, "t", env)
end

local function run(source, chunkname)
  local fn, err = load(source, chunkname, "t", env)
  if not fn then return false, "syntax", err end
  local count, started = 0, clock()
  sethook(function()
    count = count + every
    local reason = nil
    if count > max_count then reason = "instruction budget exhausted" end
    if clock() - started > max_seconds then reason = "time limit exceeded" end
    if reason and not aborted then
      local info = getinfo(2, "Sl")
      local where = (info and info.source == chunkname and info.currentline or 0)
      aborted = chunkname:sub(2) .. ":" .. where .. ": FDL_LIMIT: " .. reason
    end
    if aborted then error(aborted, 0) end
  end, "", every)
  local ok, res = pcall(fn)
  sethook()
  if aborted then return false, "runtime", aborted end
  if not ok then return false, "runtime", tostring(res) end
  return true, "ok", nil
end
return run, env
"""


class Sandbox:
    """One Lua runtime for one FDL file; call :meth:`run` then read globals with :meth:`get`."""

    def __init__(self, max_memory: int = MAX_MEMORY, max_instructions: int = MAX_INSTRUCTIONS,
                 max_seconds: float = MAX_SECONDS):
        self._lua = lupa.LuaRuntime(register_eval=False, register_builtins=False,
                                    unpack_returned_tuples=True, max_memory=max_memory,
                                    attribute_filter=self._deny_attributes)
        self._run, self.env = self._lua.execute(_BOOTSTRAP, max_instructions, max_seconds, _HOOK_EVERY)

    @staticmethod
    def _deny_attributes(obj, name, is_setting):
        raise AttributeError("Python attribute access is not allowed in FDL scripts")

    def run(self, source: str, path: str | os.PathLike) -> None:
        """Execute ``source`` (the text of ``path``); FDLScriptError on any failure."""
        if source.startswith("\x1bLua"):
            raise FDLScriptError("binary (precompiled) Lua chunks are not allowed; give Lua source", path)
        try:
            ok, kind, message = self._run(source, CHUNKNAME)
        except lupa.LuaMemoryError:
            raise FDLScriptError("script exceeded the memory limit "
                                 f"({MAX_MEMORY // (1024 * 1024)} MB)", path) from None
        except lupa.LuaError as exc:
            raise FDLScriptError(f"Lua error: {exc}", path) from None
        if not ok:
            raise _script_error(kind, str(message), path)

    def get(self, name: str):
        """A global the script defined, converted to Python (None when absent)."""
        return to_python(self.env[name])


def _script_error(kind: str, message: str, path) -> FDLScriptError:
    text, line = message, None
    prefix = CHUNKNAME[1:] + ":"
    if text.startswith(prefix):                    # "FDL:12: message"
        head, _, rest = text[len(prefix):].partition(":")
        if head.isdigit():
            line, text = int(head) or None, rest.strip()
    if "FDL_LIMIT:" in text:
        reason = text.split("FDL_LIMIT:", 1)[1].strip()
        return FDLScriptError(f"script stopped: {reason} (an endless loop?)", path, line)
    if "not enough memory" in text:
        return FDLScriptError("script exceeded the memory limit "
                              f"({MAX_MEMORY // (1024 * 1024)} MB)", path, line)
    if "attempt to call a nil value" in text:
        text += " (os, io, require, dofile and other system functions are not available in FDL)"
    label = "syntax error" if kind == "syntax" else "Lua error"
    return FDLScriptError(f"{label}: {text}", path, line)


def to_python(value, _depth: int = 0):
    """Lua value -> Python: tables with keys 1..n become lists, other tables dicts."""
    if _depth > 32:
        raise ValueError("tables nested too deeply")
    if lupa.lua_type(value) == "table":
        items = list(value.items())
        keys = [k for k, _ in items]
        if all(isinstance(k, int) and not isinstance(k, bool) for k in keys) and \
                sorted(keys) == list(range(1, len(keys) + 1)):
            return [to_python(v, _depth + 1) for _, v in sorted(items, key=lambda kv: kv[0])]
        return {k: to_python(v, _depth + 1) for k, v in items}
    if lupa.lua_type(value) is not None:        # functions, userdata, threads
        return value
    if isinstance(value, float) and value.is_integer() and abs(value) < 2**53:
        return value
    return value
