#pragma once
// Texture recovery figures against a known true texture (issue 7, item 11). They moved down
// to lib/vision/texture_recovery.h (issue 23: the colorization's ground-truth figures use
// them too, and a pipeline must not depend on another); these names keep the transfer's
// code and tests as they were.
#include "vision/texture_recovery.h"

namespace retex::transfer {

using vision::RecoveryOptions;
using vision::RecoveryFigures;
using vision::TruthFrame;
using vision::truthAtDensity;
using vision::boxProjectedTruth;
using vision::gainMatched;
using vision::truthImage;
using vision::measureRecovery;
using vision::measureRecoveryOverCrops;
using vision::autocorrelationSimilarity;
using vision::truthSymmetryDeg;
using vision::NaiveTexture;
using vision::naiveBaseTexture;

}  // namespace retex::transfer
