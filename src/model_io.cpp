// Model hand-over: the user's pin.Model arrives as its Boost serialization, the binary archive
// (saveToBinary into a pinocchio.serialization.StreamBuffer: what itd_pin.compiled sends) or
// the text one (pin.Model.saveToString). Kept in its own translation unit: the serialization
// headers are the heaviest part of the build and compile in parallel with the algorithms.
#include <string>

#include "pinocchio/multibody.hpp"
#include "pinocchio/serialization.hpp"

namespace itd_pin_core
{
  void load_model(pinocchio::Model & model, const std::string & data, bool binary)
  {
    if (!binary)
    {
      model.loadFromString(data);
      return;
    }
    boost::asio::streambuf buffer;
    buffer.sputn(data.data(), std::streamsize(data.size()));
    model.loadFromBinary(buffer);
  }
} // namespace itd_pin_core
