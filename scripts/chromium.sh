# Sourced by the scripts that drive headless Chromium: sets $browser (Debian's chromium,
# installed with apt-get when missing and running as root) and defines run_browser NAME ARGS...
# (a fresh profile per run, its console log in $tmp/console-NAME.log; $tmp must be set).
browser=""
for b in chromium chromium-browser google-chrome; do
  command -v "$b" >/dev/null 2>&1 && { browser=$(command -v "$b"); break; }
done
if [ -z "$browser" ]; then
  if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
    echo "chromium: installing chromium with apt-get"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q chromium >/dev/null 2>&1 || {
      apt-get update -q >/dev/null
      apt-get install -y -q chromium >/dev/null
    }
    browser=$(command -v chromium)
  else
    echo "chromium: no Chromium and no apt-get as root to install it" >&2
    exit 1
  fi
fi

run_browser() {
  # --no-sandbox: root in a container; a fresh profile per run.
  timeout 120 "$browser" --headless=new --no-sandbox --disable-gpu --no-first-run \
    --user-data-dir="$tmp/profile-$1" --enable-logging=stderr --v=0 \
    --virtual-time-budget=5000 "${@:2}" 2>"$tmp/console-$1.log"
}
