"""A small MLP that names the static hand gesture of one 57-feature frame (PyTorch, CPU, one thread)."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from maple_rl.errors import UserError
from maple_rl.prior.gesture_data import NUM_FEATURES, GestureDataset

DEFAULT_MODEL_PATH = (
    Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "maple-rl" / "gestures.pt"
)


@dataclass(frozen=True)
class GestureClassifierConfig:
    """Network size and training schedule; the defaults train in about a second on one CPU thread."""

    hidden_size: int = 64
    epochs: int = 15
    batch_size: int = 64
    lr: float = 1e-3
    weight_decay: float = 1e-4
    seed: int = 0


def _build_network(num_classes: int, hidden_size: int) -> nn.Module:
    return nn.Sequential(
        nn.Linear(NUM_FEATURES, hidden_size),
        nn.ReLU(),
        nn.Linear(hidden_size, hidden_size),
        nn.ReLU(),
        nn.Linear(hidden_size, num_classes),
    )


class GestureClassifier:
    """Feature normalisation + MLP + class names: everything needed to label frames."""

    def __init__(
        self,
        network: nn.Module,
        mean: np.ndarray,
        std: np.ndarray,
        class_names: tuple[str, ...],
        config: GestureClassifierConfig,
    ) -> None:
        self.network = network.eval()
        self.mean = np.asarray(mean, dtype=np.float32)
        self.std = np.asarray(std, dtype=np.float32)
        self.class_names = tuple(class_names)
        self.config = config

    def predict(self, frames: np.ndarray) -> np.ndarray:
        """Predicted class index of each frame (frames: N x 57)."""
        frames = np.asarray(frames, dtype=np.float32)
        if frames.ndim != 2 or frames.shape[1] != NUM_FEATURES:
            raise ValueError(f"gesture frames must be N x {NUM_FEATURES}, got shape {frames.shape}")
        with torch.no_grad():
            logits = self.network(torch.from_numpy((frames - self.mean) / self.std))
        return logits.argmax(dim=1).numpy()

    def predict_names(self, frames: np.ndarray) -> list[str]:
        """Predicted gesture name of each frame."""
        return [self.class_names[i] for i in self.predict(frames)]

    def save(self, path: str | Path) -> Path:
        """Write state dict, normalisation statistics, class names and config to `path`."""
        path = Path(path).expanduser()
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save(
            {
                "state_dict": self.network.state_dict(),
                "mean": torch.from_numpy(self.mean),
                "std": torch.from_numpy(self.std),
                "class_names": list(self.class_names),
                "config": asdict(self.config),
            },
            path,
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> GestureClassifier:
        """Read a classifier written by `save`."""
        path = Path(path).expanduser()
        if not path.is_file():
            raise UserError(
                f"no gesture model at {path}; train one with `maple-rl gestures eval --data PATH`"
            )
        saved = torch.load(path, map_location="cpu", weights_only=True)
        config = GestureClassifierConfig(**saved["config"])
        network = _build_network(len(saved["class_names"]), config.hidden_size)
        network.load_state_dict(saved["state_dict"])
        return cls(network, saved["mean"].numpy(), saved["std"].numpy(), tuple(saved["class_names"]), config)


def train_gesture_classifier(
    dataset: GestureDataset, config: GestureClassifierConfig | None = None
) -> GestureClassifier:
    """Fit the MLP on the training split with cross-entropy and Adam (one CPU thread)."""
    config = config or GestureClassifierConfig()
    torch.set_num_threads(1)
    generator = torch.Generator().manual_seed(config.seed)
    torch.manual_seed(config.seed)
    mean = dataset.X_train.mean(axis=0)
    std = dataset.X_train.std(axis=0) + 1e-6  # guards a constant feature
    inputs = torch.from_numpy((dataset.X_train - mean) / std)
    labels = torch.from_numpy(dataset.y_train)
    network = _build_network(len(dataset.class_names), config.hidden_size)
    optimizer = torch.optim.Adam(network.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    for _ in range(config.epochs):
        order = torch.randperm(len(inputs), generator=generator)
        for start in range(0, len(inputs), config.batch_size):
            batch = order[start : start + config.batch_size]
            loss = nn.functional.cross_entropy(network(inputs[batch]), labels[batch])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
    return GestureClassifier(network, mean, std, dataset.class_names, config)


def load_or_train_classifier(
    dataset: GestureDataset, model_path: str | Path | None = None, retrain: bool = False
) -> tuple[GestureClassifier, bool]:
    """The saved classifier at `model_path` (default: the user cache), or a freshly trained and saved one;
    also whether it trained."""
    model_path = Path(model_path or DEFAULT_MODEL_PATH).expanduser()
    if model_path.is_file() and not retrain:
        classifier = GestureClassifier.load(model_path)
        if classifier.class_names != dataset.class_names:
            raise UserError(f"the model at {model_path} knows other gestures; pass --retrain")
        return classifier, False
    classifier = train_gesture_classifier(dataset)
    classifier.save(model_path)
    return classifier, True
