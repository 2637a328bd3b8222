"""Faults injected into real runs by the tests."""

import multiprocessing

import torch

if multiprocessing.parent_process() is not None:
    raise RuntimeError("injected fault: this module cannot be imported in a worker process")


def sphere_in_main_process_only(params: torch.Tensor) -> dict[str, torch.Tensor]:
    return {"fitness": -(params**2).sum(dim=1), "bc": params[:, :2].clone()}


def wrong_fitness_shape(params: torch.Tensor) -> dict[str, torch.Tensor]:
    return {"fitness": params[:, :1], "bc": params[:, :2]}


def no_bc(params: torch.Tensor) -> dict[str, torch.Tensor]:
    return {"fitness": params.sum(dim=1)}
