"""benchmarks/bench_model.py: the convolution FLOPs it reports with each network's time."""
import pytest

from tests.conftest import load_benchmark

torch = pytest.importorskip("torch")


def load():
    return load_benchmark("bench_model")


def test_conv_flops_counts_two_per_multiply_add_of_every_convolution():
    bench = load()
    net = torch.nn.Sequential(torch.nn.Conv2d(3, 4, 3, padding=1), torch.nn.ReLU(),
                              torch.nn.Conv2d(4, 2, 1), torch.nn.MaxPool2d(2),
                              torch.nn.Conv2d(2, 6, 3, padding=1, groups=2))
    x = torch.zeros(1, 3, 6, 8)
    expected = 2 * 3 * 9 * 4 * 48 + 2 * 4 * 1 * 2 * 48 + 2 * 1 * 9 * 6 * 12
    assert bench.conv_flops(net, x) == expected
    assert bench.conv_flops(net, x) == expected  # the hooks are removed after each count


def test_the_compact_network_at_320x256_is_the_documented_size():
    from depthfill.model import ModelConfig, build_model

    bench = load()
    flops = bench.conv_flops(build_model(ModelConfig(arch="compact")).eval(), torch.zeros(1, 3, 256, 320))
    fast = bench.conv_flops(build_model(ModelConfig(arch="compact", width=8)).eval(), torch.zeros(1, 3, 256, 320))
    assert 9.0e9 < flops < 10.0e9  # "9.5 GFLOPs a 320x256 forward" (docs/results/README.md)
    assert 3.6 < flops / fast < 4.1  # the fast network: a quarter of the FLOPs
