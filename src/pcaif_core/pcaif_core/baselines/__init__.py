"""Baselines of the capacity experiment (fig. 6): MTRNN (appendix A) and RNN+FM, both trained by
backpropagation through time written in numpy (:mod:`pcaif_core.baselines.bptt`); their
gradients are checked against finite differences in the tests."""

from pcaif_core.baselines.bptt import Adam, LeakyRNN
from pcaif_core.baselines.mtrnn import MTRNN, MTRNNConfig, mtrnn_loss, train_mtrnn
from pcaif_core.baselines.rnn_fm import RNNFM, RNNFMConfig, rnn_fm_loss, train_rnn_fm

__all__ = ["Adam", "LeakyRNN", "MTRNN", "MTRNNConfig", "mtrnn_loss", "train_mtrnn", "RNNFM", "RNNFMConfig",
           "rnn_fm_loss", "train_rnn_fm"]
