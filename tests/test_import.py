import subprocess
import sys


def test_import_is_light():
    """Importing the package and its readers must not pull in TensorFlow, Keras or h5py."""
    code = ("import sys, toolsub, toolsub.datasets, toolsub.io, toolsub.actions, "
            "toolsub.published, toolsub.fetch, toolsub.cli, toolsub.models, toolsub.features.esf, "
            "toolsub.features.superquadrics, toolsub.models.superquadric; "
            "print(sorted(m for m in ('tensorflow', 'keras', 'h5py', 'matplotlib') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
