"""Baselines of the capacity experiment (fig. 6): MTRNN (appendix A) and RNN+FM, both trained by
backpropagation through time written in numpy (:mod:`pcaif_apps.baselines.bptt`); their
gradients are checked against finite differences in the tests."""

from pcaif_apps.baselines.bptt import Adam, LeakyRNN
from pcaif_apps.baselines.mtrnn import MTRNN, MTRNNConfig, mtrnn_loss, train_mtrnn
from pcaif_apps.baselines.rnn_fm import RNNFM, RNNFMConfig, rnn_fm_loss, train_rnn_fm

__all__ = ["Adam", "LeakyRNN", "MTRNN", "MTRNNConfig", "mtrnn_loss", "train_mtrnn", "RNNFM", "RNNFMConfig",
           "rnn_fm_loss", "train_rnn_fm"]
