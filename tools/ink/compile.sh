#!/bin/sh
# Compile an Ink source with inkjs's compiler: tools/ink/compile.sh IN.ink OUT.json
# (npm install in tools/ink first; node_modules is not committed).
set -e
here=$(cd "$(dirname "$0")" && pwd)
exec node "$here/node_modules/inkjs/bin/inkjs-compiler.js" "$1" -o "$2"
