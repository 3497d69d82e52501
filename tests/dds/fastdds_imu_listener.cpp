// imufuse_fastdds_listener: reads sensor_msgs/msg/Imu from a DDS topic with
// eProsima Fast DDS, as a ROS 2 node on rmw_fastrtps would, to prove that our
// Cyclone DDS publisher interoperates with it. Test tool: discovery and data
// stay on the loopback.
//
// stdout: "matched" when the reader matches a writer, then one line per
// sample (see print_sample), each flushed so a test can follow it live.
// Exit 0 after --count samples, 1 on timeout or error, 2 on bad options.

#include "sensor_msgs/msg/ImuPubSubTypes.h"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/log/StdoutErrConsumer.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include <boost/program_options.hpp>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <mutex>
#include <string>

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using ImuMsg = sensor_msgs::msg::dds_::Imu_;

namespace {

constexpr const char* kProgram = "imufuse_fastdds_listener";
// The name rmw gives the type on the wire; writers of any other name do not
// match, so a change in the generator's naming must fail loudly here.
constexpr const char* kTypeName = "sensor_msgs::msg::dds_::Imu_";
// Participant indices the peers list covers; the same range as
// MaxAutoParticipantIndex in tests/dds/cyclonedds-loopback.xml.
constexpr uint32_t kMaxParticipantIndex = 29;
// Above this, the unicast port of index kMaxParticipantIndex exceeds 65535
// (and Fast DDS would exit() from inside PortParameters).
constexpr uint32_t kMaxDomain = 232;

struct Options {
    uint32_t domain = 0;
    std::string topic = "rt/imufuse/imu";
    uint64_t count = 1;
    double timeout = 20.0;
    bool reliable = false;
};

// Returns 0 to run, otherwise 1 + the exit status (so --help exits 0).
int parse_options(int argc, char** argv, Options& opt) {
    namespace po = boost::program_options;
    po::options_description desc(
        std::string("Usage: ") + kProgram +
        " --domain N [options]\n"
        "Reads sensor_msgs/msg/Imu with Fast DDS over the loopback; prints \"matched\", then\n"
        "\"imu sec nanosec frame_id gx gy gz ax ay az avc0 avc4 avc8 lac0 lac4 lac8 oc0\" per sample.\n"
        "Options");
    desc.add_options()
        ("help,h", "show this help")
        ("domain", po::value<uint32_t>(&opt.domain)->required(), "DDS domain id (0..232)")
        ("topic", po::value<std::string>(&opt.topic)->default_value(opt.topic), "DDS topic name")
        ("count", po::value<uint64_t>(&opt.count)->default_value(opt.count),
         "exit 0 after this many samples (>= 1)")
        ("timeout", po::value<double>(&opt.timeout)->default_value(opt.timeout),
         "exit 1 if --count samples have not arrived after this many seconds")
        ("reliable", po::bool_switch(&opt.reliable),
         "reliable reader (default: best effort, ROS 2 sensor-data QoS)");
    po::variables_map vm;
    try {
        po::store(po::parse_command_line(argc, argv, desc), vm);
        if (vm.count("help") != 0) {
            std::cout << desc << '\n';
            return 1;
        }
        po::notify(vm);
    } catch (const po::error& e) {
        std::cerr << kProgram << ": " << e.what() << " (see --help)\n";
        return 3;
    }
    if (opt.domain > kMaxDomain || opt.count == 0 || !(opt.timeout > 0.0) || opt.topic.empty()) {
        std::cerr << kProgram << ": need --domain <= " << kMaxDomain
                  << ", --count >= 1, --timeout > 0 and a topic name\n";
        return 3;
    }
    return 0;
}

rtps::Locator_t loopback_locator(uint32_t port) {
    rtps::Locator_t loc;
    loc.kind = LOCATOR_KIND_UDPv4;
    rtps::IPLocator::setIPv4(loc, 127, 0, 0, 1);
    loc.port = port;
    return loc;
}

// Lo has no multicast, so everything the default configuration does by
// multicast is done by unicast on 127.0.0.1, and nothing leaves the host.
fdds::DomainParticipantQos participant_qos(uint32_t domain) {
    fdds::DomainParticipantQos qos = fdds::PARTICIPANT_QOS_DEFAULT;
    qos.name("imufuse_fastdds_listener");

    // Shared memory would be used with other Fast DDS processes and bypass
    // the UDP path the Cyclone publisher and real ROS 2 hosts take.
    qos.transport().use_builtin_transports = false;
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->interfaceWhiteList.emplace_back("127.0.0.1");
    qos.transport().user_transports.push_back(udp);

    // Port 0: Fast DDS puts in the well-known port of the participant id it
    // picks (moving to the next id when a port is taken).
    auto& wire = qos.wire_protocol();
    wire.builtin.metatrafficUnicastLocatorList.push_back(loopback_locator(0));
    wire.default_unicast_locator_list.push_back(loopback_locator(0));
    // Explicit ports rather than port 0: Fast DDS would expand port 0 to only
    // maxInitialPeersRange (4) participant ids.
    for (uint32_t id = 0; id <= kMaxParticipantIndex; ++id) {
        wire.builtin.initialPeersList.push_back(loopback_locator(wire.port.getUnicastPort(domain, id)));
    }
    return qos;
}

void print_sample(const ImuMsg& m) {
    const auto& h = m.header();
    const auto& w = m.angular_velocity();
    const auto& a = m.linear_acceleration();
    const auto& avc = m.angular_velocity_covariance();
    const auto& lac = m.linear_acceleration_covariance();
    std::printf("imu %d %u %s %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                static_cast<int>(h.stamp().sec()), static_cast<unsigned>(h.stamp().nanosec()),
                h.frame_id().c_str(), w.x(), w.y(), w.z(), a.x(), a.y(), a.z(), avc[0], avc[4], avc[8],
                lac[0], lac[4], lac[8], m.orientation_covariance()[0]);
    std::fflush(stdout);
}

// Runs on Fast DDS's event/receive threads; main only waits for `done`.
class Listener : public fdds::DataReaderListener {
public:
    explicit Listener(uint64_t wanted) : wanted_(wanted) {}

    void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& status) override {
        if (status.current_count_change > 0) {
            std::lock_guard<std::mutex> lock(mutex_);
            std::printf("matched\n");
            std::fflush(stdout);
        }
    }

    void on_data_available(fdds::DataReader* reader) override {
        ImuMsg msg;
        fdds::SampleInfo info;
        while (reader->take_next_sample(&msg, &info) == ReturnCode_t::RETCODE_OK) {
            if (!info.valid_data) {
                continue;
            }
            std::lock_guard<std::mutex> lock(mutex_);
            // Exactly --count lines, even if more arrive before we exit.
            if (received_ < wanted_) {
                print_sample(msg);
                if (++received_ == wanted_) {
                    done_.notify_all();
                }
            }
        }
    }

    // Silence here is the usual symptom of a QoS mismatch (e.g. --reliable
    // against a best-effort writer): say so rather than just time out.
    void on_requested_incompatible_qos(fdds::DataReader*,
                                       const fdds::RequestedIncompatibleQosStatus& status) override {
        std::cerr << kProgram << ": a writer has incompatible QoS (policy id " << status.last_policy_id
                  << ")\n";
    }

    bool wait(std::chrono::steady_clock::time_point deadline) {
        std::unique_lock<std::mutex> lock(mutex_);
        return done_.wait_until(lock, deadline, [this] { return received_ >= wanted_; });
    }

    uint64_t received() {
        std::lock_guard<std::mutex> lock(mutex_);
        return received_;
    }

private:
    const uint64_t wanted_;
    std::mutex mutex_;
    std::condition_variable done_;
    uint64_t received_ = 0;
};

int run(const Options& opt) {
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(opt.timeout));

    // Stdout is the protocol: everything Fast DDS logs goes to stderr.
    fdds::Log::ClearConsumers();
    auto consumer = std::make_unique<fdds::StdoutErrConsumer>();
    consumer->stderr_threshold(fdds::Log::Kind::Info);
    fdds::Log::RegisterConsumer(std::move(consumer));
    fdds::Log::SetVerbosity(fdds::Log::Kind::Warning);

    fdds::TypeSupport type(new sensor_msgs::msg::dds_::Imu_PubSubType());
    if (type.get_type_name() != kTypeName) {
        std::cerr << kProgram << ": generated type is named '" << type.get_type_name() << "', not '"
                  << kTypeName << "'\n";
        return 1;
    }

    auto* factory = fdds::DomainParticipantFactory::get_instance();
    fdds::DomainParticipant* participant = factory->create_participant(opt.domain, participant_qos(opt.domain));
    if (participant == nullptr) {
        std::cerr << kProgram << ": cannot create a participant on domain " << opt.domain << '\n';
        return 1;
    }

    Listener listener(opt.count);
    int status = 1;
    const char* failed = nullptr;
    fdds::Topic* topic = nullptr;
    fdds::Subscriber* subscriber = nullptr;
    if (type.register_type(participant) != ReturnCode_t::RETCODE_OK) {
        failed = "register the type";
    } else if ((topic = participant->create_topic(opt.topic, kTypeName, fdds::TOPIC_QOS_DEFAULT)) == nullptr) {
        failed = "create the topic";
    } else if ((subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT)) == nullptr) {
        failed = "create the subscriber";
    } else {
        fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
        rq.reliability().kind = opt.reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
        rq.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
        rq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
        rq.history().depth = 5;
        if (subscriber->create_datareader(topic, rq, &listener) == nullptr) {
            failed = "create the data reader";
        } else if (listener.wait(deadline)) {
            status = 0;
        } else {
            std::cerr << kProgram << ": timeout after " << opt.timeout << " s: " << listener.received() << " of "
                      << opt.count << " samples on domain " << opt.domain << " topic " << opt.topic << '\n';
        }
    }
    if (failed != nullptr) {
        std::cerr << kProgram << ": cannot " << failed << '\n';
    }

    // No teardown: Debian's Fast DDS 2.9 (built with statistics) frees its
    // StatisticsReaderImpl through a base of another size when a reader is
    // deleted, which ASan reports (new-delete-type-mismatch) in the
    // sanitizer run. The process ends here, its threads and callbacks with
    // it, so nothing can use `listener` after its scope.
    fdds::Log::Flush();
    std::fflush(stdout);
    std::cout.flush();
    std::_Exit(status);
}

}  // namespace

int main(int argc, char** argv) {
    Options opt;
    if (const int r = parse_options(argc, argv, opt); r != 0) {
        return r - 1;
    }
    try {
        return run(opt);
    } catch (const std::exception& e) {
        std::cerr << kProgram << ": " << e.what() << '\n';
        return 1;
    }
}
