"""A PyTorch training loop with vc3d's Chamfer distance as its loss.

A small decoder maps a learned code per shape to a cloud of points; it learns three shapes
(sphere, cube surface, torus) by minimising vc3d.chamfer_distance to points sampled on them. The
loss is the one line a PyTorch3D user changes:

    loss = vc3d.chamfer_distance(pred, target).mean()   # was pytorch3d.loss.chamfer_distance

Run:  PYTHONPATH=build/python /usr/bin/python3 examples/python/train_point_decoder.py [--steps N]
"""

import argparse
import math

import torch

import vc3d


def sample_shapes(n_points, generator):
    """(3, n_points, 3): points on a unit sphere, the surface of a cube of side 1.4, a torus."""
    u = torch.rand(n_points, 3, generator=generator)
    sphere = torch.nn.functional.normalize(torch.randn(n_points, 3, generator=generator), dim=1)
    face = torch.randint(0, 6, (n_points,), generator=generator)
    cube = (u - 0.5) * 1.4
    axis = face % 3
    cube[torch.arange(n_points), axis] = torch.where(face < 3, 0.7, -0.7)
    a, b = 2 * math.pi * u[:, 0], 2 * math.pi * u[:, 1]
    torus = torch.stack([(0.7 + 0.3 * torch.cos(b)) * torch.cos(a),
                         (0.7 + 0.3 * torch.cos(b)) * torch.sin(a), 0.3 * torch.sin(b)], dim=1)
    return torch.stack([sphere, cube, torus])


class PointDecoder(torch.nn.Module):
    """Code (B, C) -> points (B, N, 3): an MLP that outputs all N points at once."""

    def __init__(self, n_shapes, n_points, code_size=16, hidden=128):
        super().__init__()
        self.codes = torch.nn.Embedding(n_shapes, code_size)
        self.mlp = torch.nn.Sequential(
            torch.nn.Linear(code_size, hidden), torch.nn.ReLU(),
            torch.nn.Linear(hidden, hidden), torch.nn.ReLU(),
            torch.nn.Linear(hidden, n_points * 3))
        self.n_points = n_points

    def forward(self, shape_ids):
        return self.mlp(self.codes(shape_ids)).view(-1, self.n_points, 3)


def train(steps=150, n_points=512, seed=0, lr=3e-3):
    """Trains the decoder; returns the loss (mean Chamfer distance, squared) of every step."""
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)
    target = sample_shapes(n_points, generator)  # (3, N, 3)
    model = PointDecoder(n_shapes=3, n_points=n_points)
    optimizer = torch.optim.Adam(model.parameters(), lr=lr)
    ids = torch.arange(3)
    losses = []
    for _ in range(steps):
        pred = model(ids)
        loss = vc3d.chamfer_distance(pred, target).mean()  # vc3d's forward and C++ backward
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    return losses


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--points", type=int, default=1024)
    args = parser.parse_args()
    losses = train(steps=args.steps, n_points=args.points)
    for step in range(0, len(losses), max(1, len(losses) // 10)):
        print(f"step {step:5d}  chamfer {losses[step]:.5f}")
    print(f"step {len(losses) - 1:5d}  chamfer {losses[-1]:.5f}  ({losses[0] / losses[-1]:.1f}x lower)")


if __name__ == "__main__":
    main()
