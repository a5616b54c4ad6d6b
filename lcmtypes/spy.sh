#!/usr/bin/env bash
# Monitor fluentpick traffic with the reference LCM tools.
#
#   lcmtypes/spy.sh [--lcm-url URL] [--jar PATH]   build the type jar, then start lcm-spy with it
#   lcmtypes/spy.sh --build-only [--jar PATH]      only build the jar
#   lcmtypes/spy.sh --python OUTDIR                generate the Python types into OUTDIR
#
# Types come from lcmtypes/fluentpick/*.lcm through the official lcm-gen of the project's
# virtual environment (scripts/venv.sh; override with FLUENTPICK_VENV). Java classes are compiled
# against the lcm.jar shipped in the lcm wheel; lcm-spy finds them on the CLASSPATH. lcm-spy is
# a Swing GUI: it needs a display (or Xvfb).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
venv="${FLUENTPICK_VENV:-$root/.venv}"
jar="$root/target/lcm-types/fluentpick-types.jar"
url="${LCM_DEFAULT_URL:-udpm://239.255.76.67:7667?ttl=0}"
build_only=0
python_out=""

usage() { sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; }
die() { echo "spy.sh: $*" >&2; exit 1; }

while [ $# -gt 0 ]; do
    case "$1" in
        --lcm-url) [ $# -ge 2 ] || die "--lcm-url needs a URL"; url="$2"; shift 2 ;;
        --lcm-url=*) url="${1#*=}"; shift ;;
        --jar) [ $# -ge 2 ] || die "--jar needs a path"; jar="$2"; shift 2 ;;
        --build-only) build_only=1; shift ;;
        --python) [ $# -ge 2 ] || die "--python needs an output directory"; python_out="$2"; shift 2 ;;
        -h|--help) usage; exit 0 ;;
        *) die "unknown argument '$1' (try --help)" ;;
    esac
done

lcm_gen="$venv/bin/lcm-gen"
[ -x "$lcm_gen" ] || die "no lcm-gen in $venv: run scripts/venv.sh"
shopt -s nullglob
files=("$here"/fluentpick/*.lcm)
[ ${#files[@]} -gt 0 ] || die "no .lcm files in $here/fluentpick"

if [ -n "$python_out" ]; then
    mkdir -p "$python_out"
    "$lcm_gen" -p --ppath "$python_out" "${files[@]}"
    echo "Python types for ${#files[@]} files in $python_out"
    exit 0
fi

lcm_jar="$(find "$venv/lib" -path '*/share/java/lcm.jar' -print -quit)"
[ -n "$lcm_jar" ] || die "no lcm.jar in the lcm wheel under $venv/lib"
command -v javac >/dev/null || die "javac not found (install a JDK, e.g. openjdk-17-jdk-headless)"
command -v jar >/dev/null || die "jar not found (install a JDK)"

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$lcm_gen" -j --jpath "$work/src" "${files[@]}"
mapfile -t sources < <(find "$work/src" -name '*.java' | sort)
javac -J-XX:TieredStopAtLevel=1 -nowarn -encoding UTF-8 -cp "$lcm_jar" -d "$work/classes" "${sources[@]}"
mkdir -p "$(dirname "$jar")"
jar -J-XX:TieredStopAtLevel=1 cf "$jar" -C "$work/classes" .
echo "built $jar (${#sources[@]} classes)"

[ "$build_only" = 1 ] && exit 0
export CLASSPATH="$jar${CLASSPATH:+:$CLASSPATH}"
exec "$venv/bin/lcm-spy" --lcm-url="$url"
