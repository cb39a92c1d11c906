"""The Lua worker process: runs FDL scripts in a fresh, restricted Lua 5.4 state (lupa), apart from
the engine, so that the engine can always stop it from outside.

:mod:`.sandbox` starts this file as a child process (``python luaworker.py``) and talks to it over
its standard input and output: each request is a length-prefixed pickle ``(source, chunkname,
limits)``, each reply one ``(kind, message, globals)``. The file imports only the standard library
and lupa (it runs without the package), so it starts in a few tens of milliseconds.

Inside the worker the script runs:

- in an environment built from a whitelist of pure functions (no ``os``, ``io``, ``require``,
  ``debug``, ``coroutine``, ``collectgarbage``, ``string.dump``), with ``load`` limited to text
  chunks in the same environment, the string metatable locked, and no ``__gc`` finalisers;
- under lupa's memory cap and a count hook (instruction budget, wall clock) that uses only values
  captured before the script runs, so a script that replaces library functions cannot disarm it.

The hook cannot see time spent inside one C call (``string.rep``, a backtracking ``find``); for that
the engine kills the whole process after a wall-clock limit. The script's globals are converted
to plain Python here, with raw table access only (no metamethods run), limits on depth, entries and
string bytes, and a shared subtable converted once.
"""

from __future__ import annotations

import pickle
import signal
import struct
import sys
import time

HEADER = struct.Struct("<Q")          # the byte length of each pickled message

# Runs once per script in an unrestricted state: builds the sandbox environment and returns
# run(source, chunkname) -> kind, message (kind "ok", "syntax" or "runtime"), plus the env.
BOOTSTRAP = r"""
local sethook, getinfo = debug.sethook, debug.getinfo
local load, pcall, xpcall, error, type, pairs = load, pcall, xpcall, error, type, pairs
local rawget, setmetatable, tostring = rawget, setmetatable, tostring
local pack, unpack, byte = table.pack, table.unpack, string.byte
local max_count, max_seconds, every, label, clock = ...

local env = {}
for _, name in ipairs({"assert", "error", "ipairs", "next", "pairs", "rawequal", "rawget",
    "rawlen", "rawset", "select", "getmetatable", "tonumber", "tostring", "type", "_VERSION"}) do
  env[name] = _G[name]
end
for _, lib in ipairs({"math", "table", "utf8", "string"}) do
  local copy = {}
  for k, v in pairs(_G[lib]) do copy[k] = v end
  env[lib] = copy
end
env.string.dump = nil
local string_meta = getmetatable("")
string_meta.__index = env.string     -- ("x"):dump() must not reach the real library
string_meta.__metatable = false      -- and the script cannot change the strings' metatable
env._G = env

-- Finalisers would run when the state closes, after the limits are gone: there are none.
env.setmetatable = function(t, mt)
  if type(mt) == "table" and rawget(mt, "__gc") ~= nil then
    error("__gc finalisers are not allowed in FDL", 2)
  end
  return setmetatable(t, mt)
end

-- Once a limit is hit, no pcall/xpcall inside the script may swallow the abort.
local aborted = nil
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
  if byte(chunk, 1) == 27 then error("load: binary (precompiled) chunks are not allowed in FDL", 2) end
  return load(chunk, name, "t", env)
end

local function run(source, chunkname)
  local fn, err = load(source, chunkname, "t", env)
  if not fn then return "syntax", err end
  local count, started = 0, clock()
  sethook(function()
    count = count + every
    local reason = nil
    if count > max_count then reason = "instruction budget exhausted" end
    if clock() - started > max_seconds then reason = "time limit exceeded" end
    if reason and not aborted then
      local info = getinfo(2, "Sl")
      local where = 0
      if info and info.source == chunkname then where = info.currentline end
      aborted = label .. ":" .. where .. ": FDL_LIMIT: " .. reason
    end
    if aborted then error(aborted, 0) end
  end, "", every)
  local ok, res = pcall(fn)
  sethook()
  if aborted then return "runtime", aborted end
  if ok then return "ok", nil end
  local kind = type(res)              -- never call the error object's own __tostring
  if kind == "string" then return "runtime", res end
  if kind == "number" then return "runtime", tostring(res) end
  return "runtime", "error object is a " .. kind .. ", not a message"
end
return run, env
"""

#: Globals of the environment itself, never returned as the script's.
BASE_NAMES = frozenset(("assert", "error", "ipairs", "next", "pairs", "rawequal", "rawget", "rawlen",
                        "rawset", "select", "getmetatable", "tonumber", "tostring", "type", "_VERSION",
                        "math", "table", "utf8", "string", "_G", "setmetatable", "pcall", "xpcall", "load"))


class LuaObject:
    """A Lua value with no Python counterpart (a function, coroutine or userdata), by its type."""

    def __init__(self, kind: str):
        self.kind = kind

    def __repr__(self) -> str:
        return f"<Lua {self.kind}>"

    def __eq__(self, other) -> bool:
        return isinstance(other, LuaObject) and other.kind == self.kind

    __hash__ = None


class ConversionError(Exception):
    """The script's values cannot be handed to the engine (too large, self-referring, not text)."""


class Converter:
    """Lua values -> Python with raw access only: tables with keys 1..n become lists, others dicts."""

    def __init__(self, lupa, identity, max_depth: int, max_entries: int, max_bytes: int):
        self._lua_type = lupa.lua_type
        self._identity = identity       # table -> a number of its own (lupa wraps it anew each time)
        self.max_depth, self.max_entries, self.max_bytes = max_depth, max_entries, max_bytes
        self.entries = self.bytes = 0
        self._done: dict = {}           # table number -> its converted value
        self._open: set = set()         # tables being converted (a cycle meets one again)

    def _text(self, raw: bytes) -> str:
        self.bytes += len(raw)
        if self.bytes > self.max_bytes:
            raise ConversionError(f"the script's strings exceed {self.max_bytes // (1024 * 1024)} MB")
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError:
            raise ConversionError("a string is not UTF-8 text") from None

    def count(self) -> None:
        """One more value handed over; ConversionError past the limit."""
        self.entries += 1
        if self.entries > self.max_entries:
            raise ConversionError(f"the script's tables hold more than {self.max_entries} values")

    def _key(self, key):
        if isinstance(key, bytes):
            return self._text(key)
        if isinstance(key, (bool, int, float)):
            return key
        raise ConversionError(f"a table key is a {self._lua_type(key)}; keys must be names or numbers")

    def value(self, value, depth: int = 0):
        if isinstance(value, bytes):
            return self._text(value)
        kind = self._lua_type(value)
        if kind is None:                               # nil, booleans, numbers
            return value
        if kind != "table":
            return LuaObject(kind)
        if depth >= self.max_depth:
            raise ConversionError(f"tables nested more than {self.max_depth} levels deep")
        tag = self._identity(value)
        if tag in self._done:
            return self._done[tag]
        if tag in self._open:
            raise ConversionError("a table contains itself")
        self._open.add(tag)
        items = []
        for k, v in value.items():                     # lua_next: raw, no metamethods
            self.count()
            items.append((self._key(k), v))
        keys = [k for k, _ in items]
        if all(type(k) is int for k in keys) and sorted(keys) == list(range(1, len(keys) + 1)):
            items.sort(key=lambda kv: kv[0])
            result = [self.value(v, depth + 1) for _, v in items]
        else:
            result = {k: self.value(v, depth + 1) for k, v in items}
        self._open.discard(tag)
        self._done[tag] = result
        return result


def run_script(lupa, source: bytes, chunkname: str, limits: dict):
    """Run one script in a fresh state; ``(kind, message, globals)``, globals None on failure."""
    lua = lupa.LuaRuntime(register_eval=False, register_builtins=False, unpack_returned_tuples=True,
                          encoding=None, max_memory=limits["memory"],
                          attribute_filter=_deny_attributes)
    try:
        run, env = lua.execute(BOOTSTRAP, limits["instructions"], limits["seconds"], limits["every"],
                               chunkname[1:].encode(), time.monotonic)
        kind, message = run(source, chunkname.encode())
        if kind != b"ok":
            return kind.decode(), _decode(message), None
        ids = lua.execute("local ids, n = setmetatable({}, {__mode = 'k'}), 0\n"
                          "return function(t) local i = ids[t] if not i then n = n + 1; ids[t] = n; "
                          "i = n end return i end")
        convert = Converter(lupa, ids, limits["depth"], limits["entries"], limits["bytes"])
        rawget = lua.eval("rawget")
        names = [k for k in env.keys() if isinstance(k, bytes)]
        result = {}
        for raw_name in names:
            convert.count()
            name = convert.value(raw_name)
            if name not in BASE_NAMES:
                result[name] = convert.value(rawget(env, raw_name))
        return "ok", None, result
    except lupa.LuaMemoryError:
        return "memory", None, None
    except ConversionError as exc:
        return "convert", str(exc), None
    except lupa.LuaError as exc:
        return "runtime", str(exc), None


def _decode(message) -> str:
    if isinstance(message, bytes):
        return message.decode("utf-8", "replace")
    return str(message)


def _deny_attributes(obj, name, is_setting):
    raise AttributeError("Python attribute access is not allowed in FDL scripts")


def _read_exactly(stream, n: int) -> bytes | None:
    data = b""
    while len(data) < n:
        chunk = stream.read(n - len(data))
        if not chunk:
            return None
        data += chunk
    return data


def main() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # Ctrl-C is the engine's to handle
    source, sink = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr                          # nothing may write into the reply stream
    try:
        import resource

        cap = 2 * 1024 ** 3                          # a backstop: Lua itself is capped far lower
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    except (ImportError, ValueError, OSError):
        pass
    import lupa.lua54 as lupa

    sink.write(b"R")
    sink.flush()
    while True:
        header = _read_exactly(source, HEADER.size)
        if header is None:
            return
        body = _read_exactly(source, HEADER.unpack(header)[0])
        if body is None:
            return
        script, chunkname, limits = pickle.loads(body)
        reply = pickle.dumps(run_script(lupa, script, chunkname, limits), protocol=pickle.HIGHEST_PROTOCOL)
        sink.write(HEADER.pack(len(reply)) + reply)
        sink.flush()


if __name__ == "__main__":
    main()
