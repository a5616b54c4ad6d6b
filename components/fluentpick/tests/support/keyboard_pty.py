# `fluentpick up --teacher keyboard` on a pseudo-terminal, driven by key presses as a person
# types them: space (dead-man), b (record), w held (auto-repeat every 40 ms) for 3 s, n (stop).
# Prints what the status line showed, the last status line, and whether the terminal's
# settings were restored (line buffering and echo back on) after Ctrl-C.
import json, os, pty, select, sys, termios, time

binary, cwd = sys.argv[1], sys.argv[2]
pid, fd = pty.fork()
if pid == 0:
    os.chdir(cwd)
    os.execv(binary, [binary, "up", "--teacher", "keyboard"])
out = b""

def pump(seconds):
    global out
    end = time.time() + seconds
    while time.time() < end:
        r, _, _ = select.select([fd], [], [], 0.02)
        if r:
            try:
                out += os.read(fd, 65536)
            except OSError:
                return

pump(3.0)
os.write(fd, b" ")
pump(0.3)
os.write(fd, b"b")
pump(1.0)
end = time.time() + 3.0
while time.time() < end:
    os.write(fd, b"w")
    pump(0.04)
os.write(fd, b"n")
pump(6.0)
os.write(fd, b"\x03")
pump(2.0)
_, status = os.waitpid(pid, 0)
lflag = termios.tcgetattr(fd)[3]
text = out.decode(errors="replace").replace("\x1b[K", "")
lines = [l.strip() for l in text.replace("\r", "\n").split("\n") if " | " in l and "INFO" not in l]
phases = []
for l in lines:
    p = l.split("|")[0].strip()
    if not phases or phases[-1] != p:
        phases.append(p)
print(json.dumps({"phases": phases, "last": lines[-1] if lines else "",
                  "restored": bool(lflag & termios.ICANON) and bool(lflag & termios.ECHO),
                  "exit": status}))
