-- A real editor talking to `hpts lsp`: Neovim (0.7 or later), headless.
--
--   HPTS_LSP_CMD="/path/to/repo/.venv/bin/hpts lsp" \
--     nvim --headless -u NONE -l? (0.9+)   or
--   nvim --headless -u NONE -c "luafile tools/editors/nvim_check.lua" FILE.hpts
--
-- Opens FILE.hpts, starts the server through Neovim's own LSP client, waits for
-- its diagnostics, then asks hover, definition, completion and formatting at the
-- position given by HPTS_CHECK_LINE / HPTS_CHECK_COL (0-based) and prints one
-- JSON object on stdout (the test `tests/test_hpts_lsp_nvim.py` reads it):
--   {"diagnostics": [...], "hover": "...", "definition": [...],
--    "completion": [...labels], "formatted": "...", "client": "hpts"}
-- then quits.  Exit status 0 when the server answered, 1 otherwise.

local cmd = vim.split(os.getenv("HPTS_LSP_CMD") or "hpts lsp", " ", { trimempty = true })
local line = tonumber(os.getenv("HPTS_CHECK_LINE") or "0")
local col = tonumber(os.getenv("HPTS_CHECK_COL") or "0")
local buf = vim.api.nvim_get_current_buf()
local file = vim.api.nvim_buf_get_name(buf)

local out = { client = nil, diagnostics = {}, completion = {}, definition = {} }
local function finish(status)
  io.stdout:write(vim.fn.json_encode(out) .. "\n")
  io.stdout:flush()
  vim.cmd((status == 0) and "qall!" or "cquit! 1")
end

local id = vim.lsp.start_client({
  name = "hpts",
  cmd = cmd,
  root_dir = vim.fn.fnamemodify(file, ":h"),
})
if not id then
  out.error = "the client did not start"
  finish(1)
  return
end
vim.lsp.buf_attach_client(buf, id)

-- the server is up once it answered `initialize`
local ok = vim.wait(30000, function()
  local c = vim.lsp.get_client_by_id(id)
  return c ~= nil and c.initialized
end, 50)
if not ok then
  out.error = "the server did not initialise in 30 s"
  finish(1)
  return
end
out.client = vim.lsp.get_client_by_id(id).name

-- diagnostics as Neovim stores them (vim.diagnostic), published by the server
vim.wait(30000, function() return #vim.diagnostic.get(buf) > 0 end, 50)
for _, d in ipairs(vim.diagnostic.get(buf)) do
  table.insert(out.diagnostics, { lnum = d.lnum, col = d.col, message = d.message,
                                  severity = d.severity })
end

local params = {
  textDocument = { uri = vim.uri_from_bufnr(buf) },
  position = { line = line, character = col },
}
local function ask(method, p)
  local res = vim.lsp.buf_request_sync(buf, method, p, 30000)
  if not res or not res[id] then return nil end
  return res[id].result
end

local h = ask("textDocument/hover", params)
if h and h.contents then
  out.hover = type(h.contents) == "table" and (h.contents.value or "") or tostring(h.contents)
end
local d = ask("textDocument/definition", params)
if d then
  if d.uri then d = { d } end
  for _, loc in ipairs(d) do
    table.insert(out.definition, { uri = loc.uri or loc.targetUri,
                                   line = (loc.range or loc.targetRange).start.line })
  end
end
local c = ask("textDocument/completion", params)
if c then
  for _, item in ipairs(c.items or c) do table.insert(out.completion, item.label) end
end
local edits = ask("textDocument/formatting", {
  textDocument = params.textDocument,
  options = { tabSize = 4, insertSpaces = true },
})
if edits then
  vim.lsp.util.apply_text_edits(edits, buf, "utf-16")
  out.formatted = table.concat(vim.api.nvim_buf_get_lines(buf, 0, -1, false), "\n") .. "\n"
end
vim.lsp.stop_client(id, true)
finish(0)
