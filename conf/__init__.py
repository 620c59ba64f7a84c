"""lightsq's Hydra configs, installed as the package ``lightsq.conf``.

setuptools' ``package-dir`` maps this folder to ``lightsq/conf`` in a wheel (and in an
editable install), so :mod:`lightsq.configs` finds the YAML files by importing the package
rather than through the source tree.
"""
