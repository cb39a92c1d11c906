#!/bin/sh
# Prints the path of a working python<VERSION> interpreter: from PATH, else from pyenv.
# Exits 2 with one line when there is none. Usage: tools/find_python.sh 3.13
version="$1"
for candidate in "python$version" "$(pyenv prefix "$version" 2>/dev/null)/bin/python$version"; do
    path=$(command -v "$candidate" 2>/dev/null) || continue
    if "$path" -c "import sys; sys.exit(sys.version_info[:2] != tuple(map(int, '$version'.split('.'))))" 2>/dev/null; then
        echo "$path"
        exit 0
    fi
done
echo "fdl_addon: Python $version is needed (for bpy); install it (e.g. 'pyenv install $version' or your distribution's python$version) and run make again" >&2
exit 2
