"""What the Python benchmarks record of the machine they ran on."""
import subprocess


def cpu_model():
    """The CPU's model name as lscpu gives it ("?" where lscpu is missing or says nothing)."""
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "?"
